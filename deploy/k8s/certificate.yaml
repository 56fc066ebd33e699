# The API port's certificate, issued and renewed by cert-manager into the Secret that the
# Deployment mounts at /etc/slopesteer/tls (tls.crt, tls.key, ca.crt). slopesteer re-reads the
# files within 30 s of a renewal; no restart is needed. Point issuerRef at your issuer.
apiVersion: cert-manager.io/v1
kind: Certificate
metadata:
  name: slopesteer
  labels: { app: slopesteer }
spec:
  secretName: slopesteer-tls
  duration: 2160h     # 90 days
  renewBefore: 360h   # 15 days
  privateKey: { algorithm: ECDSA, size: 256, rotationPolicy: Always }
  usages: [server auth]
  dnsNames:
    - slopesteer
    - slopesteer.default.svc
    - slopesteer.default.svc.cluster.local
  issuerRef:
    kind: ClusterIssuer
    name: internal-ca
