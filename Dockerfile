# DDFS Lab image: the API/dashboard and the job worker run from the same image.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 DDFS_DATA_DIR=/var/lib/ddfs
WORKDIR /app
COPY pyproject.toml README.md alembic.ini ./
COPY backend ./backend
COPY frontend ./frontend
COPY migrations ./migrations
RUN pip install --no-cache-dir -e . && mkdir -p /var/lib/ddfs
EXPOSE 8000
# `ddfs serve` runs the migrations to head, then uvicorn.
CMD ["ddfs", "serve", "--host", "0.0.0.0", "--port", "8000"]
