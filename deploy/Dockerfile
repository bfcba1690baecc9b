# syntax=docker/dockerfile:1
# deploy/Dockerfile: pendulumd and pendulumctl in a slim Debian image.
#
#   docker build -f deploy/Dockerfile -t pendulumd .        # from the repository root
#   docker run -d --name pendulumd -p 127.0.0.1:8080:8080 -v pendulumd-data:/var/lib/pendulumd pendulumd
#
# Build stage: Debian bookworm with the -dev packages, `make` as on a
# workstation. Runtime stage: bookworm-slim with the shared libraries only,
# a non-root user, the database on a volume, a HEALTHCHECK on /healthz.
# deploy/Dockerfile.dockerignore keeps build/, bin/ and var/ out of the context.

FROM debian:bookworm AS build
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
        build-essential pkg-config ca-certificates nodejs npm \
        libmicrohttpd-dev libjansson-dev libopenblas-dev libsqlite3-dev libcurl4-openssl-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# `deps` is a no-op once the packages above are in (it installs what a newer
# Makefile wants); `dashboard` builds the web assets the daemon embeds; then
# only the two binaries (no unit tests), stripped into /out.
RUN make deps dashboard \
 && make -j"$(nproc)" BUILD=build build/pendulumd build/pendulumctl \
 && mkdir -p /out \
 && install -s -m 0755 build/pendulumd build/pendulumctl /out/

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
        libmicrohttpd12 libjansson4 libopenblas0-pthread libsqlite3-0 libcurl4 ca-certificates \
        sqlite3 \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 pendulumd \
 && useradd --system --uid 10001 --gid pendulumd --home-dir /var/lib/pendulumd \
        --shell /usr/sbin/nologin pendulumd \
 && mkdir -p /var/lib/pendulumd \
 && chown pendulumd:pendulumd /var/lib/pendulumd \
 && chmod 0750 /var/lib/pendulumd
COPY --from=build /out/ /usr/local/bin/
# The sweep task script, for the Kubernetes Indexed Job (deploy/k8s/).
COPY deploy/slurm/train-array.sh /usr/local/share/pendulumd/train-array.sh

# Listen on all interfaces inside the container; publish the port on the
# host's loopback (-p 127.0.0.1:8080:8080) or put a proxy in front.
ENV PENDULUMD_LISTEN=0.0.0.0:8080 \
    PENDULUMD_DB=/var/lib/pendulumd/pendulumd.db
VOLUME ["/var/lib/pendulumd"]
EXPOSE 8080
# Numeric, so that Kubernetes' runAsNonRoot can check it.
USER 10001:10001
WORKDIR /var/lib/pendulumd

# pendulumctl is in the image anyway: no curl needed. /healthz takes no token.
# (If you change PENDULUMD_LISTEN's port, change it here too.)
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
    CMD ["pendulumctl", "--server", "http://127.0.0.1:8080", "health"]

# SIGTERM drains and checkpoints (up to ~30 s): docker stop -t 60.
STOPSIGNAL SIGTERM
ENTRYPOINT ["pendulumd"]
CMD ["serve"]
