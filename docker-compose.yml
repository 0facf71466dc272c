# DDFS Lab on PostgreSQL: `docker compose up`, then open http://localhost:8000
# The same DDFS_* variables configure a run outside Docker (see README, Configuration).
name: ddfs-lab

x-ddfs-env: &ddfs-env
  DDFS_DATABASE_URL: postgresql+psycopg://ddfs:ddfs@db:5432/ddfs
  DDFS_DATA_DIR: /var/lib/ddfs
  DDFS_MAX_UPLOAD_MB: "512"
  DDFS_JOB_BACKEND: procrastinate
  DDFS_LOG_LEVEL: info
  # Served on 0.0.0.0, so access control is on (ddfs serve refuses otherwise): create the
  # first admin with `docker compose exec api ddfs user add NAME --role admin`, and list the
  # names users type into the browser (the Host header is checked against them).
  DDFS_AUTH: "on"
  DDFS_ALLOWED_HOSTS: localhost,127.0.0.1,::1

services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: ddfs
      POSTGRES_PASSWORD: ddfs
      POSTGRES_DB: ddfs
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U ddfs -d ddfs"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  api:
    build: .
    image: ddfs-lab:latest
    # Migrations first (ddfs migrate), then the server; `ddfs serve` would migrate too,
    # the explicit step makes a failed migration visible as its own error.
    command: ["sh", "-c", "ddfs migrate && ddfs serve --host 0.0.0.0 --port 8000"]
    environment: *ddfs-env
    ports:
      - "8000:8000"
    volumes:
      - ddfsdata:/var/lib/ddfs
    depends_on:
      db:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request,sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health').status == 200 else 1)"]
      interval: 10s
      timeout: 5s
      retries: 6
    restart: unless-stopped

  worker:
    image: ddfs-lab:latest
    command: ["ddfs", "worker"]
    environment: *ddfs-env
    volumes:
      - ddfsdata:/var/lib/ddfs
    depends_on:
      db:
        condition: service_healthy
      api:
        condition: service_healthy
    restart: unless-stopped

volumes:
  pgdata:
  ddfsdata:
