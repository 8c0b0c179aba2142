# Several arealightd replicas behind nginx. Scenes live in the replica that received them, so the
# balancer routes by scene id (consistent hashing on /v1/scenes/{id}/...): upload with
# PUT /v1/scenes/{id} (a client-chosen id) so the upload and later renders meet on one replica.
#   AREALIGHT_TOKEN=... docker compose -f docker/compose.yaml up --build --scale arealightd=3
# A replica listens on 0.0.0.0, so it needs the token (docs/security.md); nginx passes the upstream's
# name "arealight" as Host, and the health check asks 127.0.0.1.
services:
  arealightd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["--max-scenes-mb", "2048", "--queue", "16",
              "--allow-host", "arealight", "localhost", "127.0.0.1"]
    environment:
      AREALIGHT_TOKEN: ${AREALIGHT_TOKEN:?set AREALIGHT_TOKEN}
    restart: unless-stopped
  balancer:
    image: nginx:1.22
    volumes:
      - ./nginx.conf:/etc/nginx/nginx.conf:ro
    ports:
      - "8080:8080"
    depends_on:
      - arealightd
