# Several arealightd replicas on one shared store behind nginx, which routes by a consistent hash
# of the scene id (docker/nginx/arealight.conf, the file the loopback test runs too):
#   AREALIGHT_TOKEN=... docker compose -f docker/compose.yaml up --build
#   AREALIGHT_TOKEN=... AREALIGHT_REPLICAS=4 docker compose -f docker/compose.yaml up --build
# Every replica mounts the volume `store`: a scene uploaded through any replica is on disk for all.
# The hash keeps a scene on one replica (its GPU copy warm there); if that replica dies, the next
# one on the ring loads the scene from the store. Each answer names its replica (the container's
# host name) in X-Arealight-Replica.
# Each replica reserves one NVIDIA GPU (NVIDIA Container Toolkit). On a machine without one, drop
# the `deploy.resources` block: the replicas then render on llvmpipe.
services:
  arealightd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: arealight:0.1.0
    environment:
      AREALIGHT_TOKEN: ${AREALIGHT_TOKEN:?set AREALIGHT_TOKEN}
      AREALIGHT_STORE: /var/lib/arealight/store
      # nginx passes the upstream's name as Host; the health check asks 127.0.0.1.
      AREALIGHT_ALLOW_HOST: "arealight localhost 127.0.0.1"
      AREALIGHT_MAX_SCENES_MB: "2048"
      # The most working memory one frame may need (a bigger request is 400); the render thread
      # holds one such working set per backend, so host memory needs scenes + 2 x this.
      AREALIGHT_FRAME_MEMORY_MB: "2048"
      AREALIGHT_QUEUE: "16"
    volumes:
      - store:/var/lib/arealight/store
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8080/v1/health"]
      interval: 10s
      timeout: 3s
      start_period: 30s
    # SIGTERM drains (streams end after their frame, the running frame finishes) within this.
    stop_grace_period: 60s
    restart: unless-stopped
    deploy:
      replicas: ${AREALIGHT_REPLICAS:-2}
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]
  balancer:
    image: nginx:1.22
    volumes:
      # The image's nginx.conf includes conf.d/*.conf inside its http block.
      - ./nginx/arealight.conf:/etc/nginx/conf.d/default.conf:ro
    ports:
      - "8080:8080"
    depends_on:
      arealightd:
        condition: service_healthy
    restart: unless-stopped
volumes:
  store: {}
