# The platform's one image: the web app, migrations, workers and the command line.
# Build it with `make image` (or `docker compose build`); nothing secret is baked in.
ARG BASE_IMAGE=debian:bookworm-slim
FROM ${BASE_IMAGE}

# Debian's Python 3.11; bubblewrap jails participant code and util-linux's setpriv drops the
# jailed child to a user of its own.
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3 python3-venv bubblewrap util-linux ca-certificates \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 990 --home-dir /srv/data --shell /usr/sbin/nologin sasslab

ENV VIRTUAL_ENV=/opt/sasslab \
    PATH=/opt/sasslab/bin:$PATH \
    PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    SASSLAB_NUMBA_CACHE=/srv/numba-cache \
    SASSLAB_DATA_DIR=/srv/data \
    SASSLAB_SECRETS_DIR=/run/secrets
WORKDIR /srv/sasslab

# Dependencies first, so their layer outlives code changes. deploy/wheelhouse holds wheels
# built on a host whose builds cannot reach the package index (`make wheels`); when it holds
# none, pip uses the index.
COPY deploy/wheelhouse /wheelhouse
COPY pyproject.toml ./
RUN python3 -m venv /opt/sasslab \
    && python3 -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))" > /tmp/requirements.txt \
    && if ls /wheelhouse/*.whl >/dev/null 2>&1; then offline="--no-index"; else offline=""; fi \
    && pip install --no-cache-dir $offline --find-links /wheelhouse "setuptools>=77" -r /tmp/requirements.txt \
    && rm -rf /wheelhouse /tmp/requirements.txt

# The code editor's files come from npm (`npm ci` in the checkout, which `make` runs).
COPY node_modules/codemirror node_modules/codemirror
COPY alembic.ini README.md ./
COPY app app
COPY worker worker
COPY benchmarks benchmarks
COPY migrations migrations
COPY study_assets study_assets
COPY templates templates
# The checkout's layout is the app's (templates, migrations and study files beside the code).
RUN pip install --no-cache-dir --no-deps --no-build-isolation -e . \
    && sasslab warm \
    && mkdir -p /srv/data && chown sasslab:sasslab /srv/data && chmod 700 /srv/data

# Web processes run as this user; workers run as root in their container, which bubblewrap
# needs to make the jail (each jailed child then drops to a uid of its own).
USER sasslab
EXPOSE 8000
CMD ["sasslab", "web", "--host", "0.0.0.0", "--port", "8000"]
