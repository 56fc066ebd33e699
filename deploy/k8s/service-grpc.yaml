# gRPC clients keep one HTTP/2 connection open and send every call on it, so behind the plain
# Service (service.yaml, one virtual IP balanced per connection) a long-lived client stays on
# the pod it first reached, even after the Deployment scales out. This headless Service gives
# clients the pods' own addresses instead: balance on the client side, e.g. gRPC's
#   target "dns:///slopesteer-grpc.<namespace>.svc.cluster.local:8080" with the
#   round_robin load-balancing policy (grpc-go, grpc-java, grpcio: loadBalancingConfig),
# which re-resolves when pods come and go. Only ready pods are listed, so the drain's
# readiness 503 takes a pod out before it closes. (Or put an L7 proxy that balances per
# request, such as Envoy or an Ingress with gRPC support, in front of service.yaml.)
apiVersion: v1
kind: Service
metadata:
  name: slopesteer-grpc
  labels: { app: slopesteer }
spec:
  clusterIP: None
  selector: { app: slopesteer }
  ports:
    - { name: grpc, port: 8080, targetPort: 8080, protocol: TCP, appProtocol: kubernetes.io/h2c }
