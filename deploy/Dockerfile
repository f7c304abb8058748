# Two images for Zero to JupyterHub, built from the repository root:
#   docker build -f deploy/Dockerfile --target hub -t REGISTRY/lecture12-hub:0.1.0 .
#   docker build -f deploy/Dockerfile -t REGISTRY/lecture12-singleuser:0.1.0 .
# No layer of either image ever holds an instructor notebook (a file deleted in a later layer is still in the
# layer that added it): the build context reaches only two places (.dockerignore lets in only what they read)
# - `runtime` reads deploy/constraints.txt alone (pins, no course material) and installs every dependency of
#   lecture12[hub] with those pins: the students' image and the builder start from it, so the one slow step
#   runs once, and a new version of the course reuses its layer.
# - `builder` reads the package and the instructor notebooks and makes three things; the final stages copy
#   those and nothing else from it:
#   /out/student   the students' wheel (LECTURE12_QUIZ_KEY=service: the quiz bank without answers or
#                  feedback; the hub's quiz service checks each answer) and the pins
#   /out/hub       the hub's wheel (the bank with its key) and the pins
#   /srv/lecture12 the student edition as a git repository (course.git), for nbgitpuller
#   Both wheels carry the student edition only (setup.py), never a reference solution.
# - `hub`: the chart's own hub image (quay.io/jupyterhub/k8s-hub 4.4.0: JupyterHub 5.5.0 and
#   jupyterhub-nativeauthenticator 1.3.0) plus the hub's wheel, for the quiz service
#   (lecture12.hub.quizservice) that deploy/values.yaml runs in the hub's pod. It holds the quiz answers (no
#   reference solution): push it to a registry your students cannot pull from.
# - the last stage, the students' single-user image: `runtime`, the students' wheel and the course
#   repository. Each student's pod starts `python -m lecture12.hub.course`: nbgitpuller brings the edition
#   into ~/lecture12 on the student's volume (first start: a copy; a newer image: merged, the student's
#   edits kept), then it becomes jupyterhub-singleuser.
# The base images are build arguments (--build-arg PYTHON_BASE=... HUB_BASE=...); a base that has git and
# tini already (Debian's python3 made with mmdebstrap, as tests/test_images.py builds) skips apt.
ARG PYTHON_BASE=python:3.11.11-slim-bookworm
ARG HUB_BASE=quay.io/jupyterhub/k8s-hub:4.4.0

FROM ${PYTHON_BASE} AS runtime

ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    OPENBLAS_NUM_THREADS=1 \
    OMP_NUM_THREADS=1 \
    MKL_NUM_THREADS=1

# git for nbgitpuller (and the builder's `hub --publish`); tini reaps the kernels' children
RUN (command -v git && command -v tini) >/dev/null \
 || (apt-get update && apt-get install -y --no-install-recommends git tini && rm -rf /var/lib/apt/lists/*)
# every dependency of lecture12[hub], pinned (deploy/constraints.txt pins exactly those)
COPY deploy/constraints.txt /tmp/constraints.txt
RUN pip install -r /tmp/constraints.txt && rm /tmp/constraints.txt

FROM runtime AS builder

# setup.py's build imports the rest of pyproject's build-system.requires, which `runtime` pins already
RUN pip install setuptools==80.9.0
COPY . /src
# each wheel from a fresh copy of the sources: a build/ folder left by one would carry its bank into the other
RUN cp -r /src /tmp/student \
 && cd /tmp/student && LECTURE12_QUIZ_KEY=service pip wheel --no-deps --no-build-isolation -w /out/student . \
 && cp -r /src /tmp/hub \
 && cd /tmp/hub && pip wheel --no-deps --no-build-isolation -w /out/hub . \
 && cp /src/deploy/constraints.txt /out/student/ \
 && cp /src/deploy/constraints.txt /out/hub/ \
 && cd /src && PYTHONPATH=/src python3 -m lecture12.cli --notebooks /src/notebooks hub --publish --state /srv/lecture12

FROM ${HUB_BASE} AS hub

USER root
COPY --from=builder /out/hub /tmp/lecture12
# --no-deps: the service needs JupyterHub and tornado, which this image pins already, and numpy (pinned here)
RUN pip install --no-cache-dir --no-deps /tmp/lecture12/lecture12-*.whl numpy -c /tmp/lecture12/constraints.txt \
 && rm -rf /tmp/lecture12
USER 1000

FROM runtime AS singleuser

ENV LECTURE12_COURSE_REPO=/srv/lecture12/course.git \
    GIT_CONFIG_SYSTEM=/srv/lecture12/gitconfig

RUN useradd --create-home --uid 1000 --gid 100 --shell /bin/bash jovyan
COPY --from=builder /out/student /tmp/lecture12
RUN pip install --no-deps /tmp/lecture12/lecture12-*.whl \
 && pip check \
 && rm -rf /tmp/lecture12
COPY --from=builder /srv/lecture12 /srv/lecture12

USER 1000
WORKDIR /home/jovyan
EXPOSE 8888
ENTRYPOINT ["tini", "--"]
CMD ["python", "-m", "lecture12.hub.course"]
