# arealightd in a Debian 12 image. Build from the repository root:
#   docker build -f docker/Dockerfile -t arealight .
#   docker run --rm -e AREALIGHT_TOKEN=... -p 8080:8080 arealight  # llvmpipe (CPU); 0.0.0.0
#                                                                  # needs a token or --insecure
#   docker run --rm --gpus all -e NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility \
#              -p 8080:8080 arealight                            # NVIDIA EGL device platform
FROM debian:12
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
COPY . /src
# The same script a developer runs: every package the build and the daemon need, then the build.
RUN scripts/setup.sh && rm -rf /var/lib/apt/lists/*
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s CMD curl -fsS http://127.0.0.1:8080/v1/health || exit 1
ENTRYPOINT ["/src/build/server/arealightd", "--host", "0.0.0.0", "--port", "8080"]
