# boresim with Docker Compose.
#   docker compose -f deploy/docker-compose.yml up                      # one server, embedded SQLite in a volume
#   docker compose -f deploy/docker-compose.yml --profile postgres up   # PostgreSQL + API server + 3 workers
# The PostgreSQL profile reads its password from files, never from this file or the environment; create them once:
#   mkdir -p deploy/secrets && umask 077 && pw=$(openssl rand -hex 24) \
#     && printf %s "$pw" > deploy/secrets/pg_password \
#     && printf %s "postgres://boresim:$pw@postgres:5432/boresim" > deploy/secrets/database_url
# (deploy/secrets/ is git-ignored.) The database sees POSTGRES_PASSWORD_FILE, boresim BORESIM_DATABASE_URL_FILE.
name: boresim

x-boresim: &boresim
  build:
    context: ..
    dockerfile: Dockerfile
  image: boresim:latest
  restart: unless-stopped
  stop_grace_period: 40s            # > BORESIM_SHUTDOWN_GRACE_SECS: running jobs finish or are re-queued

services:
  boresim:
    <<: *boresim
    ports:
      - "8080:8080"
    volumes:
      - boresim-data:/data
    environment:
      BORESIM_ADDR: 0.0.0.0:8080
      BORESIM_DATA_DIR: /data
      BORESIM_SHUTDOWN_GRACE_SECS: "30"
      # BORESIM_API_KEYS: change-me   # bearer keys for POST/DELETE (off by default)

  postgres:
    image: postgres:15
    profiles: ["postgres"]
    environment:
      POSTGRES_USER: boresim
      POSTGRES_PASSWORD_FILE: /run/secrets/pg_password
      POSTGRES_DB: boresim
    secrets: [pg_password]
    volumes:
      - boresim-pg:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U boresim -d boresim"]
      interval: 5s
      timeout: 3s
      retries: 20

  boresim-pg:
    <<: *boresim
    profiles: ["postgres"]
    command: ["serve"]
    ports:
      - "8081:8080"
    environment:
      BORESIM_ADDR: 0.0.0.0:8080
      BORESIM_DATABASE_URL_FILE: /run/secrets/database_url
      BORESIM_WORKER_THREADS: "0"         # the API process computes nothing; the workers below do
      BORESIM_SHUTDOWN_GRACE_SECS: "30"
    secrets: [database_url]
    depends_on:
      postgres:
        condition: service_healthy

  worker:
    <<: *boresim
    profiles: ["postgres"]
    command: ["worker"]
    healthcheck:
      disable: true                       # a worker serves no HTTP; a dead one's leases expire and return its work
    deploy:
      replicas: 3
      resources:
        limits: {cpus: "2"}               # three workers on one host share it; each computes on two threads
    environment:
      BORESIM_DATABASE_URL_FILE: /run/secrets/database_url
      BORESIM_WORKER_THREADS: "2"         # not one thread per host core in each of the three replicas
      BORESIM_LEASE_SECS: "30"
      BORESIM_SHUTDOWN_GRACE_SECS: "30"
    secrets: [database_url]
    depends_on:
      postgres:
        condition: service_healthy

secrets:
  pg_password:
    file: ./secrets/pg_password
  database_url:
    file: ./secrets/database_url

volumes:
  boresim-data:
  boresim-pg:
