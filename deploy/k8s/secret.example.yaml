# API keys for slopesteer (one per line). Create the real Secret out of band, e.g.
#   kubectl create secret generic slopesteer-api-keys --from-file=api-keys=./api-keys
# and never commit real keys. This file shows the shape only.
apiVersion: v1
kind: Secret
metadata:
  name: slopesteer-api-keys
  labels: { app: slopesteer }
type: Opaque
stringData:
  api-keys: |
    # one key per line; lines starting with # are ignored
    replace-me-with-a-long-random-key
