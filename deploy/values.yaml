# Zero to JupyterHub (https://z2jh.jupyter.org) values for a class taking the lecture12 course.
#   helm upgrade --install lecture12 jupyterhub/jupyterhub --namespace lecture12 --create-namespace \
#        --values deploy/values.yaml
# Written against the chart's values.schema.yaml at zero-to-jupyterhub-k8s commit 48ea50e3
# (appVersion, i.e. the hub's JupyterHub, 5.5.0); tests/test_deploy.py checks every key against that schema.
# Sizing (README, "Kubernetes"): memory per student was measured with benchmarks/class_load.py.

hub:
  image:
    # deploy/Dockerfile's `hub` stage: the chart's hub image plus lecture12 with its quiz key, for the quiz
    # service below. It holds the quiz answers: keep it in a registry the students cannot pull from.
    name: registry.example.org/lecture12-hub
    tag: "0.1.0"
  config:
    JupyterHub:
      # accounts that a classmate cannot claim: a student signs up with a password, and the account stays
      # locked until the instructor approves it at /hub/authorize (README, "Kubernetes": approve a name only
      # once its student has confirmed, in person or through the LMS, that they signed it up)
      authenticator_class: nativeauthenticator.NativeAuthenticator
    NativeAuthenticator:
      open_signup: false
      minimum_password_length: 10
      check_common_password: true
      # no lockout: NativeAuthenticator counts the failed logins of a name from every client and then refuses
      # even the right password, so anyone could lock a classmate, or the instructor, out during an exam.
      # Limit how fast one address may try passwords at the ingress instead (deploy/login-limit.yaml).
      allowed_failed_logins: 0
    Authenticator:
      # plain names only: a name is a path in URLs and a field in the quiz records and the class's reports
      # (NativeAuthenticator alone would take a line separator such as U+2028 in a name)
      username_pattern: "^[a-z][a-z0-9_-]{0,30}$"
      # NativeAuthenticator authorizes an admin's sign-up by itself: whoever signs up first under this name
      # is the admin. Name it at deploy time (README, "Accounts on Kubernetes"), one that no student can
      # guess, and sign it up before the class has the address:
      #   helm upgrade ... --set 'hub.config.Authenticator.admin_users[0]=NAME'
      # The hub refuses to start with this placeholder (which no one can sign up under: it is no valid
      # name) or with a role name such as `instructor` or `admin` (hub.extraConfig below).
      admin_users:
        - "<set at deploy time>"
      # no roster (allowed_users): NativeAuthenticator would authorize every name on it at sign-up, so the
      # first to sign up with a classmate's name would have the account. Every sign-up waits for approval;
      # whoever the instructor approved may log in.
      allow_all: true
      # a portable Unix user name that is no folder of the class loop (submitted, on-time, ...): a sign-up
      # as `submitted`, or with a line break in the name, is refused before it waits for approval
      # (lecture12.hub.accounts.HUB_USERNAME_PATTERN; tests/test_usernames.py checks the two are the same)
      username_pattern: '\A(?!(?:autograded|feedback|late|on\-time|release|source|submissions|submitted)\Z)[a-z_][a-z0-9_-]{0,30}\Z'
    Spawner:
      # each server's JUPYTERHUB_API_TOKEN (its kernels inherit it) may call the quiz service, and no more
      server_token_scopes:
        - users:activity!user
        - access:servers!server
        - access:services!service=quiz
  extraConfig:
    # run by the chart's jupyterhub_config.py after hub.config, with `c` the hub's configuration
    lecture12-admin: |
      import re
      _names = [name.lower() for name in c.Authenticator.get("admin_users", [])]
      _pattern = c.Authenticator.get("username_pattern", "")
      _roles = {"instructor", "admin", "administrator", "root", "teacher", "professor", "prof", "lecturer",
                "ta", "tutor", "grader", "staff", "course", "hub", "jupyter", "jovyan", "user", "test", "demo"}
      _refused = [name for name in _names
                  if not re.fullmatch(_pattern, name) or re.sub(r"[^a-z]", "", name) in _roles]
      if not _names or _refused:
          raise SystemExit(
              "lecture12: hub.config.Authenticator.admin_users must name, at deploy time, an admin that no "
              f"student can guess and sign up first (refused: {_refused or 'no name'}); "
              "see README, 'Accounts on Kubernetes'"
          )
  # what a student (role `user`) may do: their own things, and call the quiz service
  loadRoles:
    user:
      scopes:
        - self
        - access:services!service=quiz
  # the quiz service (lecture12/hub/quizservice.py), started by the hub in its pod: it checks the answers
  # with the full bank of the hub image and appends each answer, under the hub's user name, to
  # records.jsonl on the hub's persistent volume (/srv/jupyterhub, the chart's hub-db-dir)
  services:
    quiz:
      url: http://hub:10101
      command:
        - python3
        - -m
        - lecture12.hub.quizservice
        - --ip=0.0.0.0
        - --records=/srv/jupyterhub/quiz/records.jsonl
  # the students' pods reach it at the hub's Kubernetes Service, port 10101
  service:
    extraPorts:
      - name: quiz
        port: 10101
        targetPort: 10101
  networkPolicy:
    allowedIngressPorts:
      - 10101

# the hub is reached over HTTPS only, through an ingress that holds its certificate (ingress-nginx, which
# redirects HTTP to HTTPS, and cert-manager with a Let's Encrypt ClusterIssuer named `letsencrypt`; or
# create the secret `lecture12-tls` from your institution's certificate and drop the annotation). Put
# your host name in both places, and in deploy/login-limit.yaml.
ingress:
  enabled: true
  ingressClassName: nginx
  hosts:
    - hub.example.org
  annotations:
    cert-manager.io/cluster-issuer: letsencrypt
    nginx.ingress.kubernetes.io/force-ssl-redirect: "true"
  tls:
    - hosts:
        - hub.example.org
      secretName: lecture12-tls

proxy:
  service:
    # not the chart's default LoadBalancer, which would serve the proxy's plain HTTP port to the world:
    # only the ingress reaches the proxy
    type: ClusterIP

singleuser:
  image:
    # build and push deploy/Dockerfile, then name it here
    name: registry.example.org/lecture12-singleuser
    tag: "0.1.0"
  # pull the baked student edition into ~/lecture12 (nbgitpuller), then start jupyterhub-singleuser
  cmd: [python, -m, lecture12.hub.course]
  defaultUrl: /lab/tree/lecture12
  extraEnv:
    OPENBLAS_NUM_THREADS: "1"
    # where the kernels send a quiz answer (the image's bank has no key: lecture12.quiz asks the service)
    LECTURE12_QUIZ_URL: http://hub:10101/services/quiz/
  # the chart lets a student's pod reach the hub's port 8081 only: the quiz service's port too
  networkPolicy:
    egress:
      - to:
          - podSelector:
              matchLabels:
                app.kubernetes.io/component: hub
        ports:
          - port: 10101
  # measured (benchmarks/RESULTS.md, "Class load"): see README for the numbers behind these
  memory:
    guarantee: 400M
    limit: 1G
  cpu:
    guarantee: 0.05
    limit: 1
  storage:
    type: dynamic
    capacity: 1Gi
    homeMountPath: /home/jovyan

# stop servers idle for an hour (jupyterhub-idle-culler, run by the chart)
cull:
  enabled: true
  timeout: 3600
  every: 300

scheduling:
  # pack students onto as few nodes as possible, and keep two seats warm for a class arriving at once
  userScheduler:
    enabled: true
  podPriority:
    enabled: true
  userPlaceholder:
    enabled: true
    replicas: 2

prePuller:
  hook:
    enabled: true
  continuous:
    enabled: true
