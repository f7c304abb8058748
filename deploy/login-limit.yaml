# The hub's sign-in and sign-up pages through an Ingress of their own, whose ingress-nginx annotations limit
# how fast one client address may send passwords (deploy/values.yaml sets no lockout per user name, which
# anyone could use to lock a classmate out). Everything else goes through the chart's Ingress, unlimited:
# a class works through the proxy with many requests a second. Apply it beside the chart:
#   kubectl apply --namespace lecture12 -f deploy/login-limit.yaml
# The limit counts per client address, and a class in one room may share one (the campus NAT): the burst
# (limit-rpm x limit-burst-multiplier = 150 requests) lets a class of 60 or more log in at once; an
# attacker from one address gets 30 tries a minute against passwords of 10 characters or more that are not
# common ones (NativeAuthenticator checks both). Name the NAT in limit-allowlist to exempt it, or use your
# institution's single sign-on instead of passwords (README, "Accounts on Kubernetes").
# Same host, TLS secret and ingress class as `ingress` in deploy/values.yaml (tests/test_deploy.py checks).
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: lecture12-login
  annotations:
    nginx.ingress.kubernetes.io/limit-rpm: "30"
    nginx.ingress.kubernetes.io/limit-burst-multiplier: "5"
    nginx.ingress.kubernetes.io/force-ssl-redirect: "true"
spec:
  ingressClassName: nginx
  tls:
    - hosts:
        - hub.example.org
      secretName: lecture12-tls
  rules:
    - host: hub.example.org
      http:
        paths:
          - path: /hub/login
            pathType: Exact
            backend:
              service:
                name: proxy-public
                port:
                  name: http
          - path: /hub/signup
            pathType: Exact
            backend:
              service:
                name: proxy-public
                port:
                  name: http
