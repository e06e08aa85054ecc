# One image for every waggle service; the command picks the service:
#   docker run --network host waggle:latest detect --robot package
#
# BASE defaults to the public python:3.11-slim. For robots without a network
# (and in CI, where no registry is reachable) build on a local Debian image:
#   tools/airgap/prepare.sh && tools/airgap/build.sh
# which imports a debootstrap'ed bookworm as waggle-base:bookworm and passes
#   --build-arg BASE=waggle-base:bookworm
# Python packages come from ./wheelhouse when it holds wheels (offline,
# `pip install --no-index`), otherwise from the package index.
# Works with the classic builder (Debian's docker.io) and with BuildKit.
ARG BASE=python:3.11-slim

# ---------------------------------------------------------------- dependencies
# (rebuilt only when pyproject.toml or the wheelhouse change)
FROM ${BASE} AS deps
ENV PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_CACHE_DIR=1 PYTHONDONTWRITEBYTECODE=1
RUN python3 -m venv /opt/waggle
# Dependencies first, so that editing the source does not reinstall them.
# `wheelhous[e]` is a glob: it copies the wheelhouse when there is one, and
# nothing (no error) when there is none.
COPY pyproject.toml tools/airgap/requirements.py wheelhous[e] /build/
# Runtime deps only (no train/human extras: the image runs ONNX, no torch, no
# mediapipe) plus the build backend, so the project itself installs offline.
RUN cd /build && /opt/waggle/bin/python requirements.py pyproject.toml > requirements.txt
RUN set -eu; \
    cd /build; \
    if ls ./*.whl >/dev/null 2>&1; then \
        echo "installing from the wheelhouse ($(ls ./*.whl | wc -l) wheels, offline)"; \
        /opt/waggle/bin/pip install --no-index --find-links /build -r requirements.txt; \
    else \
        echo "no wheelhouse: installing from the package index"; \
        /opt/waggle/bin/pip install -r requirements.txt; \
    fi

# ---------------------------------------------------------------- the project, as a wheel
FROM deps AS build
COPY . /src
RUN /opt/waggle/bin/pip wheel --no-deps --no-build-isolation --no-index --wheel-dir /dist /src

# ---------------------------------------------------------------- run stage
FROM ${BASE}
ENV PATH=/opt/waggle/bin:$PATH \
    VIRTUAL_ENV=/opt/waggle \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    WAGGLE_MULTICAST=0
RUN useradd --create-home --uid 10001 --shell /bin/sh waggle
# The dependency layer is reused as long as the dependencies do not change;
# a source change only adds the small layer of the project's wheel.
COPY --from=deps /opt/waggle /opt/waggle
# The service definitions, for `waggle up` inside a container.
COPY compose.yaml /opt/waggle/share/waggle/compose.yaml
COPY deploy/ /opt/waggle/share/waggle/deploy/
# Sets a unique WAGGLE_WORKER per container (replicas share the host's
# hostname and all run as PID 1), then runs `waggle "$@"`.
COPY tools/docker/entrypoint.sh /usr/local/bin/waggle-entrypoint
COPY --from=build /dist /tmp/dist
RUN /opt/waggle/bin/pip install --no-deps --no-index --no-cache-dir /tmp/dist/*.whl \
    && rm -rf /tmp/dist \
    && waggle --version
USER waggle
WORKDIR /home/waggle
ENTRYPOINT ["/usr/local/bin/waggle-entrypoint"]
CMD ["--help"]
