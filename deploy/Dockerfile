# Two images for Zero to JupyterHub, built from the repository root:
#   docker build -f deploy/Dockerfile --target hub -t REGISTRY/lecture12-hub:0.1.0 .
#   docker build -f deploy/Dockerfile -t REGISTRY/lecture12-singleuser:0.1.0 .
# - `hub`: the chart's own hub image (quay.io/jupyterhub/k8s-hub 4.4.0: JupyterHub 5.5.0 and
#   jupyterhub-nativeauthenticator 1.3.0) plus the lecture12 package *with* its quiz key, for the quiz service
#   (lecture12.hub.quizservice) that deploy/values.yaml runs in the hub's pod. It holds the quiz answers (no
#   reference solution): push it to a registry your students cannot pull from.
# - the last stage, the students' single-user image: the course built as `make hub-env` builds the hub's
#   venv, with LECTURE12_QUIZ_KEY=service (the quiz bank without answers or feedback: the service checks
#   each answer). The installed package carries the student edition only (setup.py); the instructor notebooks
#   are read from the build context to publish the edition, and deleted with it.
# Each student's pod starts `python -m lecture12.hub.course`: nbgitpuller brings the baked edition into
# ~/lecture12 on the student's volume (first start: a copy; a newer image: merged, the student's edits kept),
# then it becomes jupyterhub-singleuser. Not built here (no Docker daemon): see README, "Kubernetes".
FROM quay.io/jupyterhub/k8s-hub:4.4.0 AS hub

USER root
COPY . /tmp/lecture12
# --no-deps: the service needs JupyterHub and tornado, which this image pins already, and numpy (pinned here)
RUN pip install --no-cache-dir --no-deps /tmp/lecture12 numpy -c /tmp/lecture12/deploy/constraints.txt \
 && rm -rf /tmp/lecture12
USER 1000

FROM python:3.11.11-slim-bookworm AS singleuser

ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    OPENBLAS_NUM_THREADS=1 \
    OMP_NUM_THREADS=1 \
    MKL_NUM_THREADS=1 \
    LECTURE12_COURSE_REPO=/srv/lecture12/course.git \
    GIT_CONFIG_SYSTEM=/srv/lecture12/gitconfig

# git for nbgitpuller; tini reaps the kernels' children
RUN apt-get update \
 && apt-get install -y --no-install-recommends git tini \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --create-home --uid 1000 --gid 100 --shell /bin/bash jovyan

COPY . /tmp/lecture12
RUN LECTURE12_QUIZ_KEY=service pip install '/tmp/lecture12[hub]' -c /tmp/lecture12/deploy/constraints.txt \
 && lecture12 --notebooks /tmp/lecture12/notebooks hub --publish --state /srv/lecture12 \
 && rm -rf /tmp/lecture12

USER 1000
WORKDIR /home/jovyan
EXPOSE 8888
ENTRYPOINT ["tini", "--"]
CMD ["python", "-m", "lecture12.hub.course"]
