apiVersion: v1
kind: Service
metadata:
  name: slopesteer
  labels: { app: slopesteer }
spec:
  selector: { app: slopesteer }
  ports:
    # TLS (HTTP/1.1 JSON and gRPC by ALPN). The ops port 9090 stays pod-local on purpose.
    - { name: https, port: 8080, targetPort: 8080, protocol: TCP, appProtocol: https }
