# The single-user image for Zero to JupyterHub: the lecture12 course with its student edition baked in.
# Build from the repository root:
#   docker build -f deploy/Dockerfile -t REGISTRY/lecture12-singleuser:0.1.0 .
# The installed package carries the student edition only (setup.py); the instructor notebooks are read from
# the build context to publish the edition, and deleted with it.
# Each student's pod starts `python -m lecture12.hub.course`: nbgitpuller brings the baked edition into
# ~/lecture12 on the student's volume (first start: a copy; a newer image: merged, the student's edits kept),
# then it becomes jupyterhub-singleuser. Not built here (no Docker daemon): see README, "Kubernetes".
FROM python:3.11.11-slim-bookworm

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
RUN pip install '/tmp/lecture12[hub]' -c /tmp/lecture12/deploy/constraints.txt \
 && lecture12 --notebooks /tmp/lecture12/notebooks hub --publish --state /srv/lecture12 \
 && rm -rf /tmp/lecture12

USER 1000
WORKDIR /home/jovyan
EXPOSE 8888
ENTRYPOINT ["tini", "--"]
CMD ["python", "-m", "lecture12.hub.course"]
