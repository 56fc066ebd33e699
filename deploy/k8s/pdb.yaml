apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: slopesteer
spec:
  minAvailable: 1
  selector:
    matchLabels: { app: slopesteer }
