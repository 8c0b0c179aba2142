# Several arealightd replicas behind nginx. Scenes live in the replica that received them, so the
# balancer routes by scene id (consistent hashing on /v1/scenes/{id}/...): upload with
# PUT /v1/scenes/{id} (a client-chosen id) so the upload and later renders meet on one replica.
#   docker compose -f docker/compose.yaml up --build --scale arealightd=3
services:
  arealightd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["--max-scenes-mb", "2048", "--queue", "16"]
    restart: unless-stopped
  balancer:
    image: nginx:1.22
    volumes:
      - ./nginx.conf:/etc/nginx/nginx.conf:ro
    ports:
      - "8080:8080"
    depends_on:
      - arealightd
