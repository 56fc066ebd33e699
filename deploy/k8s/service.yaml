apiVersion: v1
kind: Service
metadata:
  name: slopesteer
  labels: { app: slopesteer }
spec:
  selector: { app: slopesteer }
  ports:
    - { name: http, port: 8080, targetPort: 8080, protocol: TCP, appProtocol: http }
