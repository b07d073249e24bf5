# colonsim container: build on Debian bookworm, run on bookworm-slim as a non-root user with
# the database on a volume. UNTESTED: no container engine was available where this was written
# (see docs/deploy.md). Build from the repository root:
#   docker build -f deploy/docker/Dockerfile -t colonsim \
#     --build-arg COLONSIM_GIT_COMMIT="$(git rev-parse --short=12 HEAD)" .
#   docker run --rm -p 127.0.0.1:8080:8080 -v colonsim-data:/var/lib/colonsim \
#     -v "$PWD/token:/run/secrets/colonsim_token:ro" colonsim
# Extra arguments after the image name replace CMD (they go to `colonsim`), e.g. `verify`.

FROM debian:bookworm AS build
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      build-essential cmake ninja-build pkg-config git ca-certificates \
      libeigen3-dev libcpp-httplib-dev nlohmann-json3-dev libspdlog-dev libsqlite3-dev \
      libcli11-dev libceres-dev \
 && rm -rf /var/lib/apt/lists/*
# The context has no .git (Dockerfile.dockerignore): the commit that --version reports comes
# from this build argument.
ARG COLONSIM_GIT_COMMIT=unknown
ENV COLONSIM_GIT_COMMIT=$COLONSIM_GIT_COMMIT
WORKDIR /src
COPY . .
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCOLONSIM_BUILD_TESTS=OFF \
 && cmake --build /build --target colonsim \
 && strip /build/bin/colonsim
# The Debian packages that own the shared libraries the binary links, for the runtime stage.
# (dpkg's database names some libraries under /lib, others under /usr/lib: try both.)
RUN ldd /build/bin/colonsim | awk '$3 ~ /^\// {print $3}' | xargs -n1 realpath \
      | while read -r p; do dpkg -S "$p" 2>/dev/null || dpkg -S "${p#/usr}"; done \
      | cut -d: -f1 | sort -u > /build/runtime-packages.txt \
 && cat /build/runtime-packages.txt

FROM debian:bookworm-slim AS run
ARG DEBIAN_FRONTEND=noninteractive
COPY --from=build /build/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update \
 && xargs -a /tmp/runtime-packages.txt apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
 && groupadd --system colonsim \
 && useradd --system --gid colonsim --home-dir /var/lib/colonsim --shell /usr/sbin/nologin colonsim \
 && install -d -o colonsim -g colonsim -m 0750 /var/lib/colonsim
COPY --from=build /build/bin/colonsim /usr/local/bin/colonsim
COPY --from=build /src/web_static /usr/local/share/colonsim/web_static
USER colonsim
WORKDIR /var/lib/colonsim
VOLUME ["/var/lib/colonsim"]
EXPOSE 8080
# OpenMP threads sleep at barriers instead of spinning: on a shared host a spinning thread
# stalls its descheduled partner (docs/solver.md, "Integrator").
ENV OMP_WAIT_POLICY=passive
STOPSIGNAL SIGINT
# Inside the container the daemon listens on all interfaces so that the published port reaches
# it; off loopback it requires a bearer token, read from a mounted secret file.
ENTRYPOINT ["/usr/local/bin/colonsim"]
CMD ["--log-json", "serve", "--host", "0.0.0.0", "--port", "8080", \
     "--db", "/var/lib/colonsim/colonsim.db", "--token-file", "/run/secrets/colonsim_token", \
     "--static-dir", "/usr/local/share/colonsim/web_static", "--shutdown-grace-s", "30"]
