# arealightd in a Debian 12 image, in two stages. Build from the repository root:
#   docker build -f docker/Dockerfile -t arealight .
#   docker run --rm -e AREALIGHT_TOKEN=... -p 8080:8080 -v arealight-store:/var/lib/arealight/store \
#              arealight                                        # no GPU: Mesa's llvmpipe (CPU)
#   docker run --rm --gpus all -e AREALIGHT_TOKEN=... -p 8080:8080 \
#              -v arealight-store:/var/lib/arealight/store arealight   # NVIDIA EGL device
# Configuration comes from AREALIGHT_* variables (any option: AREALIGHT_MAX_SCENES_MB=4096, ...)
# or from flags after the image name. 0.0.0.0 needs a token (AREALIGHT_TOKEN) or --insecure.

# Build: the same set-up script a developer runs (every package, then the CMake build), so the
# image and the development machine cannot drift apart.
FROM debian:12 AS build
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
COPY . /src
RUN scripts/setup.sh && rm -rf /var/lib/apt/lists/*

# Runtime: only the libraries arealightd loads (setup.sh --runtime), run by a user that is not root.
FROM debian:12 AS runtime
ENV DEBIAN_FRONTEND=noninteractive
COPY scripts/setup.sh scripts/apt_install.sh /src/scripts/
RUN /src/scripts/setup.sh --runtime && rm -rf /var/lib/apt/lists/*
# GLVND picks the EGL vendor by these files: Mesa's comes with libegl-mesa0; NVIDIA's library
# (libEGL_nvidia.so.0) is mounted by the NVIDIA container runtime when the capabilities ask for
# graphics. Without a GPU, EGL falls back to Mesa's llvmpipe.
COPY docker/10_nvidia.json /usr/share/glvnd/egl_vendor.d/10_nvidia.json
ENV NVIDIA_VISIBLE_DEVICES=all \
    NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility
# The binary, and the files it serves from the paths compiled into it (proto/, web/).
COPY --from=build /src/build/server/arealightd /src/build/server/arealightd
COPY --from=build /src/proto /src/proto
COPY --from=build /src/web /src/web
RUN useradd --system --uid 10001 --user-group --home-dir /var/lib/arealight --create-home \
        --shell /usr/sbin/nologin arealight \
 && mkdir -p /var/lib/arealight/store && chown -R arealight:arealight /var/lib/arealight
USER arealight
ENV AREALIGHT_HOST=0.0.0.0 \
    AREALIGHT_PORT=8080 \
    AREALIGHT_STORE=/var/lib/arealight/store
VOLUME ["/var/lib/arealight/store"]
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s \
  CMD curl -fsS "http://127.0.0.1:${AREALIGHT_PORT}/v1/health" || exit 1
# SIGTERM drains: no new requests, open streams end after their frame, the running frame finishes.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/src/build/server/arealightd"]
