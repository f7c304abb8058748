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
      allowed_failed_logins: 5
      seconds_before_next_try: 600
    Authenticator:
      # NativeAuthenticator authorizes an admin's sign-up by itself: sign up as the instructor before the
      # class has the address
      admin_users:
        - instructor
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
