# GearWatch service image: slim Python base, the package installed, a non-root user.
FROM python:3.11-slim

# MALLOC_ARENA_MAX: 2 glibc malloc arenas instead of 8 per core cut the server's heap growth
# under 50 clients from +20 to +7 MB/min (docs/reliability.md)
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    GEARWATCH_DATA_DIR=/data \
    NUMBA_CACHE_DIR=/tmp/numba-cache \
    MALLOC_ARENA_MAX=2

RUN apt-get update \
    && apt-get install -y --no-install-recommends curl \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --create-home --uid 10001 gearwatch \
    && mkdir -p /data /inbox \
    && chown gearwatch:gearwatch /data /inbox

WORKDIR /srv/gearwatch
COPY pyproject.toml README.md ./
COPY simulator ./simulator
COPY diagnostics ./diagnostics
COPY app ./app
COPY frontend ./frontend
# editable install: app/api/routes/pages.py serves ../frontend next to the packages
RUN pip install --no-cache-dir -e . \
    && chown -R gearwatch:gearwatch /srv/gearwatch

USER gearwatch
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
    CMD curl -fsS http://127.0.0.1:8000/healthz || exit 1
CMD ["gearwatch", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "2"]
