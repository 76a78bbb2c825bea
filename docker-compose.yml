# GearWatch on several machines' worth of engines: PostgreSQL for storage, Dask distributed for
# simulation and batch work. Configuration only through GEARWATCH_ settings; secrets from env files
# that are not committed (copy deploy/gearwatch.env.example to deploy/gearwatch.env).
#
#   docker compose up -d --scale dask-worker=4
#
# Only the `proxy` (Caddy) is reachable from outside: it terminates TLS on 443 (a certificate
# from Let's Encrypt for SITE_ADDRESS, or Caddy's own CA for `localhost`) and forwards to the
# API, which listens on the internal `backend` network only (see docs/deploy.md).
#
# Checked by tests/app/test_compose.py (every command, port and variable must exist in the code).

x-gearwatch: &gearwatch
  build: .
  image: gearwatch:latest
  env_file:
    - deploy/gearwatch.env
  environment: &gearwatch-env
    GEARWATCH_DATA_DIR: /data
    GEARWATCH_DASK_SCHEDULER: tcp://dask-scheduler:8786
    GEARWATCH_AUTH: "on"
  volumes:
    - gearwatch-data:/data
  networks:
    - backend
  restart: unless-stopped

services:
  proxy:
    image: caddy:2
    # the only published ports: HTTPS (and HTTP, which Caddy redirects to HTTPS)
    ports:
      - "80:80"
      - "443:443"
      - "443:443/udp"
    environment:
      SITE_ADDRESS: ${SITE_ADDRESS:-localhost}
    volumes:
      - ./deploy/Caddyfile:/etc/caddy/Caddyfile:ro
      - caddy-data:/data
      - caddy-config:/config
    networks:
      - edge
      - backend
    depends_on:
      api:
        condition: service_healthy
    restart: unless-stopped

  api:
    <<: *gearwatch
    command: ["gearwatch", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "2"]
    # not published: reachable only on the backend network, through the proxy
    expose:
      - "8000"
    environment:
      <<: *gearwatch-env
      GEARWATCH_MAX_UPLOAD_MB: "50"
      # uvicorn takes the client address from the proxy's X-Forwarded-For (per-address rate
      # limits); only services of the internal backend network can reach the API at all
      FORWARDED_ALLOW_IPS: "*"
    depends_on:
      postgres:
        condition: service_healthy
      dask-scheduler:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8000/healthz"]
      interval: 30s
      timeout: 5s
      retries: 3
      start_period: 60s

  scheduler:
    <<: *gearwatch
    command: ["gearwatch", "batch", "/inbox", "--watch", "--json"]
    environment:
      <<: *gearwatch-env
      GEARWATCH_INBOX_DIR: /inbox
      GEARWATCH_BATCH_INTERVAL_S: "300"
    volumes:
      - gearwatch-data:/data
      - gearwatch-inbox:/inbox
    depends_on:
      postgres:
        condition: service_healthy
      dask-scheduler:
        condition: service_healthy
    # no HTTP port: the image's /healthz check (port 8000) does not apply
    healthcheck:
      disable: true

  dask-scheduler:
    <<: *gearwatch
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--dashboard-address", ":8787"]
    # The Dask protocol has no authentication (a client can run any code on the workers):
    # published on the host's loopback only; remote workers need TLS or a private network.
    ports:
      - "127.0.0.1:8786:8786"
      - "127.0.0.1:8787:8787"
    networks:  # edge only so that Docker can publish the loopback ports above
      - backend
      - edge
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8787/health"]
      interval: 10s
      timeout: 5s
      retries: 6

  dask-worker:
    <<: *gearwatch
    # one single-threaded worker per container; more with `docker compose up --scale dask-worker=N`
    command: ["dask", "worker", "tcp://dask-scheduler:8786", "--nthreads", "1", "--nworkers", "1",
              "--dashboard-address", ":8788"]
    depends_on:
      dask-scheduler:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8788/health"]
      interval: 30s
      timeout: 5s
      retries: 3

  postgres:
    image: postgres:16
    env_file:
      - deploy/postgres.env
    environment:
      POSTGRES_DB: gearwatch
      POSTGRES_USER: gearwatch
    volumes:
      - postgres-data:/var/lib/postgresql/data
    networks:
      - backend
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U gearwatch -d gearwatch"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

networks:
  edge: {}
  backend:
    internal: true  # no route to or from outside: the API, database and Dask live here

volumes:
  gearwatch-data:
  gearwatch-inbox:
  postgres-data:
  caddy-data:
  caddy-config:
