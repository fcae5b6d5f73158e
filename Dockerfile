# One image for the platform's processes: the worker today, the web app when it lands.
FROM python:3.11-slim-bookworm

# bubblewrap jails participant code; util-linux's setpriv drops the jailed child to a user.
RUN apt-get update \
    && apt-get install -y --no-install-recommends bubblewrap util-linux gcc \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /srv/sasslab
COPY pyproject.toml README.md alembic.ini ./
COPY app app
COPY worker worker
COPY benchmarks benchmarks
COPY migrations migrations
COPY study_assets study_assets
RUN pip install --no-cache-dir -e . \
    && SASSLAB_NUMBA_CACHE=/srv/numba-cache sasslab warm

ENV SASSLAB_NUMBA_CACHE=/srv/numba-cache \
    SASSLAB_DATA_DIR=/srv/data
CMD ["sasslab", "worker"]
