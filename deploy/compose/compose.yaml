# aerosph on several machines' worth of containers: Postgres, an
# S3-compatible object store (MinIO), two servers behind nginx, and CPU
# workers. See deploy/README.md ("Several servers"). From the repository root:
#   cp deploy/compose/example.env deploy/compose/.env   # then change the secrets
#   docker compose -f deploy/compose/compose.yaml up --build
# The service is then at http://localhost:8080 (the proxy).
name: aerosph

x-server: &server
  image: aerosph:local
  build:
    context: ../..
    dockerfile: deploy/compose/Dockerfile
  command: ["aerosph-server"]
  environment: &server-env
    AEROSPH_LISTEN: 0.0.0.0:8080
    AEROSPH_DATA_DIR: /var/lib/aerosph/data
    AEROSPH_WORKERS: "0"
    AEROSPH_DATABASE_URL: postgres://aerosph:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@postgres:5432/aerosph
    AEROSPH_CLIENT_TOKEN: ${AEROSPH_CLIENT_TOKEN:?set AEROSPH_CLIENT_TOKEN}
    AEROSPH_WORKER_TOKEN: ${AEROSPH_WORKER_TOKEN:?set AEROSPH_WORKER_TOKEN}
    # The names clients reach the servers by (the proxy forwards Host).
    AEROSPH_ALLOWED_HOSTS: localhost:8080,127.0.0.1:8080,proxy:8080,${AEROSPH_PUBLIC_HOST:-localhost}
    # Models and artifacts in the object store, shared by both servers.
    AEROSPH_OBJECT_STORE_URL: s3://aerosph/data
    AWS_ENDPOINT: http://minio:9000
    AWS_ACCESS_KEY_ID: ${MINIO_ROOT_USER:?set MINIO_ROOT_USER}
    AWS_SECRET_ACCESS_KEY: ${MINIO_ROOT_PASSWORD:?set MINIO_ROOT_PASSWORD}
    AWS_REGION: us-east-1
    AWS_ALLOW_HTTP: "true"
    RUST_LOG: info
  volumes:
    # Temp files of uploads in progress (and the data itself where no
    # object store is configured): one volume both servers share.
    - aerosph-data:/var/lib/aerosph/data
  depends_on:
    postgres:
      condition: service_healthy
    minio-bucket:
      condition: service_completed_successfully
  healthcheck:
    test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8080/healthz"]
    interval: 5s
    timeout: 3s
    retries: 10
  restart: unless-stopped

services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: aerosph
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
      POSTGRES_DB: aerosph
    volumes:
      - postgres:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U aerosph -d aerosph"]
      interval: 2s
      timeout: 3s
      retries: 30
    restart: unless-stopped

  minio:
    image: minio/minio:latest
    command: ["server", "/data", "--console-address", ":9001"]
    environment:
      MINIO_ROOT_USER: ${MINIO_ROOT_USER:?set MINIO_ROOT_USER}
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:?set MINIO_ROOT_PASSWORD}
    volumes:
      - minio:/data
    healthcheck:
      test: ["CMD", "mc", "ready", "local"]
      interval: 2s
      timeout: 3s
      retries: 30
    restart: unless-stopped

  # Creates the bucket once, then exits.
  minio-bucket:
    image: minio/mc:latest
    depends_on:
      minio:
        condition: service_healthy
    entrypoint: ["/bin/sh", "-c"]
    command:
      - mc alias set local http://minio:9000 "$$MINIO_ROOT_USER" "$$MINIO_ROOT_PASSWORD" && mc mb --ignore-existing local/aerosph
    environment:
      MINIO_ROOT_USER: ${MINIO_ROOT_USER:?set MINIO_ROOT_USER}
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:?set MINIO_ROOT_PASSWORD}

  server-a:
    <<: *server
  server-b:
    <<: *server

  proxy:
    image: nginx:1.27
    volumes:
      - ./nginx.conf:/etc/nginx/conf.d/default.conf:ro
    ports:
      - "${AEROSPH_PORT:-8080}:8080"
    depends_on:
      server-a:
        condition: service_healthy
      server-b:
        condition: service_healthy
    restart: unless-stopped

  # CPU workers through the proxy (scale with --scale worker=N). GPU workers:
  # add `gpus: all` and AEROSPH_BACKEND=cuda on a host with the NVIDIA runtime.
  worker:
    image: aerosph:local
    command: ["aerosph-worker"]
    environment:
      AEROSPH_SERVER: http://proxy:8080
      AEROSPH_WORKER_TOKEN: ${AEROSPH_WORKER_TOKEN:?set AEROSPH_WORKER_TOKEN}
      AEROSPH_BACKEND: cpu
      AEROSPH_WORK_DIR: /var/lib/aerosph/work
      RUST_LOG: info
    deploy:
      replicas: 2
    depends_on:
      proxy:
        condition: service_started
    restart: unless-stopped

volumes:
  postgres:
  minio:
  aerosph-data:
