# Zero to JupyterHub (https://z2jh.jupyter.org) values for a class taking the lecture12 course.
#   helm upgrade --install lecture12 jupyterhub/jupyterhub --namespace lecture12 --create-namespace \
#        --values deploy/values.yaml
# Written against the chart's values.schema.yaml at zero-to-jupyterhub-k8s commit 48ea50e3
# (appVersion, i.e. the hub's JupyterHub, 5.5.0); tests/test_deploy.py checks every key against that schema.
# Sizing (README, "Kubernetes"): memory per student was measured with benchmarks/class_load.py.

hub:
  config:
    JupyterHub:
      # each student sets a password on first login; only the names below may log in
      authenticator_class: firstuseauthenticator.FirstUseAuthenticator
    FirstUseAuthenticator:
      create_users: false
      min_password_length: 8
    Authenticator:
      admin_users:
        - instructor
      # the roster: one entry a student
      allowed_users:
        - student1
        - student2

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
