# Untested here (no Docker engine on this machine); tests/test_deploy.py validates it against the compose spec.
#   docker compose up                          SQLite on a shared volume: migrate once, then the API and a worker
#   docker compose up --scale worker=4         more workers
#   PostgreSQL: the profile starts it, the URL points migrate, the API and the workers at it (x-app below):
#   STRATOPLAN_DATABASE_URL=postgresql+psycopg://stratoplan:stratoplan@postgres:5432/stratoplan \
#     docker compose --profile postgres up
x-app: &app
  build: .
  environment:
    STRATOPLAN_DATABASE_URL: ${STRATOPLAN_DATABASE_URL:-sqlite:////srv/stratoplan/var/stratoplan.db}
    # The rest of the README's settings (no value: passed on from the shell or .env when set there, else unset).
    STRATOPLAN_API_KEYS:
    STRATOPLAN_ADMIN_KEYS:
    STRATOPLAN_CORS_ORIGINS:
    STRATOPLAN_RATE_LIMIT_PER_MINUTE:
    STRATOPLAN_RATE_LIMIT_SCOPE:
    STRATOPLAN_RETENTION_DAYS:
    STRATOPLAN_TILE_URL:
    STRATOPLAN_TILE_ATTRIBUTION:
    STRATOPLAN_MAX_BODY_BYTES:
    STRATOPLAN_LEASE_S:
    STRATOPLAN_MAX_ATTEMPTS:
    STRATOPLAN_SQLITE_BUSY_TIMEOUT_S:
    STRATOPLAN_LOG_LEVEL:
    STRATOPLAN_LOG_FORMAT:
    STRATOPLAN_WEBHOOK_SECRET:
    STRATOPLAN_WEBHOOK_TIMEOUT_S:
    STRATOPLAN_WEBHOOK_MAX_ATTEMPTS:
    STRATOPLAN_SOUNDING_DIR:
    STRATOPLAN_SOUNDING_DIR_OWNER:
    STRATOPLAN_SOUNDING_DIR_SCAN_S:
    STRATOPLAN_SOUNDING_URL_TEMPLATE:
  volumes:
    - var:/srv/stratoplan/var

services:
  migrate:
    <<: *app
    command: ["migrate"]
    restart: "no"
    depends_on:
      # With the postgres profile, migrate waits until PostgreSQL accepts connections; without it
      # (SQLite) the dependency is dropped: required: false needs Compose 2.20 or later.
      postgres:
        condition: service_healthy
        required: false

  api:
    <<: *app
    command: ["api"]
    restart: unless-stopped
    ports:
      # This host only unless STRATOPLAN_PUBLISH says otherwise (0.0.0.0:8000 for the field's network;
      # then set STRATOPLAN_API_KEYS).
      - "${STRATOPLAN_PUBLISH:-127.0.0.1:8000}:8000"
    depends_on:
      migrate:
        condition: service_completed_successfully
    healthcheck:
      # /health answers 200 while the database does; python:slim has no curl.
      test:
        - CMD
        - python
        - -c
        - "import os, sys, urllib.request; port = os.environ.get('STRATOPLAN_PORT', '8000'); sys.exit(urllib.request.urlopen('http://127.0.0.1:' + port + '/health', timeout=5).status != 200)"
      interval: 10s
      timeout: 6s
      retries: 3
      start_period: 60s

  worker:
    <<: *app
    command: ["worker"]
    restart: unless-stopped  # a worker that exits is started again
    stop_grace_period: 60s   # SIGTERM lets the current job finish
    depends_on:
      migrate:
        condition: service_completed_successfully
    healthcheck:
      # The entrypoint execs the worker, so it is PID 1: check that it is `python -m app.worker`
      # and neither stopped nor a zombie. (Its database heartbeat shows in the API's /health.)
      test:
        - CMD
        - python
        - -c
        - "import sys; argv = open('/proc/1/cmdline', 'rb').read().split(bytes(1)); state = open('/proc/1/stat').read().rsplit(')', 1)[1].split()[0]; sys.exit(0 if b'app.worker' in argv and state not in 'TtZX' else 1)"
      interval: 30s
      timeout: 5s
      retries: 3
      start_period: 10s

  postgres:
    # An exact minor tag. Tags are rebuilt for Debian fixes; pin a digest (postgres:16.6-bookworm@sha256:...)
    # from `docker buildx imagetools inspect` where a registry is reachable (none is from here).
    image: postgres:16.6-bookworm
    profiles: ["postgres"]
    restart: unless-stopped
    environment:
      POSTGRES_USER: stratoplan
      POSTGRES_PASSWORD: stratoplan
      POSTGRES_DB: stratoplan
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      # Over TCP: on a fresh volume the image's set-up server listens on its Unix socket only, and
      # pg_isready without -h would pass before migrate can connect.
      test: ["CMD-SHELL", "pg_isready -h 127.0.0.1 -U stratoplan -d stratoplan"]
      interval: 2s
      timeout: 3s
      retries: 30

volumes:
  var:
  pgdata:
