# vical's image for cluster batches (examples/cluster/kubernetes): Debian 12, the dependencies from
# the repository's own install script, the release build, `vical` on PATH.
#   docker build -f examples/cluster/Dockerfile -t vical:latest .
FROM debian:12
RUN apt-get update
COPY . /opt/vical
WORKDIR /opt/vical
RUN scripts/install-deps.sh core && rm -rf /var/lib/apt/lists/*
RUN scripts/build.sh && cmake --install build --prefix /usr/local
ENTRYPOINT ["vical"]
