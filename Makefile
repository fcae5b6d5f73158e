# Two commands on a fresh machine: `make run` and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

TEST_POSTGRES ?= postgresql+psycopg://postgres@127.0.0.1:5432/test

.PHONY: run test sandbox browser bench baselines warm clean wheels image compose-test

$(STAMP): pyproject.toml package.json
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	npm ci --no-audit --no-fund --loglevel=error  # the code editor the platform serves itself
	$(VENV)/bin/sasslab warm
	touch $(STAMP)

# The platform on its embedded default (SQLite, the embedded broker, a worker) with the demo study.
run: $(STAMP) sandbox
	$(VENV)/bin/sasslab warm
	$(VENV)/bin/sasslab serve

# Participant code runs in bubblewrap; as root on Debian or Ubuntu it is installed here.
sandbox:
	@command -v bwrap >/dev/null || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && apt-get install -y -qq bubblewrap util-linux >/dev/null; \
	  else echo "bubblewrap is missing: apt-get install bubblewrap (participant code needs it)" >&2; fi; }

# The browser tests drive Debian's Chromium (never a downloaded browser).
browser:
	@command -v chromium >/dev/null || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && apt-get install -y -qq chromium chromium-driver >/dev/null; \
	  else echo "chromium is missing: apt-get install chromium (the browser tests need it)" >&2; fi; }

# The whole suite on SQLite and, alongside it, the database tests on PostgreSQL (TEST_POSTGRES);
# SASSLAB_REQUIRE_POSTGRES=1 makes a missing server an error rather than a skip.
test: $(STAMP) sandbox browser
	$(VENV)/bin/ruff check app worker benchmarks tests migrations
	$(VENV)/bin/ruff format --check app worker benchmarks tests migrations
	$(VENV)/bin/mypy
	$(VENV)/bin/lint-imports
	$(VENV)/bin/sasslab warm  # sandboxed children read the compile cache, never write it
	npm test --silent         # the page scripts, on node's own test runner
	VENV=$(VENV) tests/passes.sh '$(TEST_POSTGRES)'

# Wheels of the platform's dependencies for the image, for builds that cannot reach the index
# (Debian's Python 3.11.2 also needs async-timeout, which this venv's newer Python does not);
# only the dependencies, so the image's dependency layer outlives code changes.
wheels: $(STAMP)
	$(PY) -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))" \
	  > deploy/wheelhouse/requirements.txt
	$(PY) -m pip wheel --quiet --wheel-dir deploy/wheelhouse -r deploy/wheelhouse/requirements.txt \
	  "setuptools>=77" "async-timeout>=4.0.3"
	rm -f deploy/wheelhouse/requirements.txt deploy/wheelhouse/sasslab-*.whl  # the code is copied, not a wheel

# The images docker-compose.yml runs (the platform, PostgreSQL, Redis, the TLS proxy).
image: wheels
	if docker compose version >/dev/null 2>&1; then docker compose build; else docker-compose build; fi

# The stack on this machine: built, up with 2 web processes and 3 workers, walked, torn down.
compose-test: $(STAMP)
	deploy/compose-test

bench: $(STAMP)
	$(VENV)/bin/sasslab bench

baselines: $(STAMP)
	$(VENV)/bin/sasslab baselines

clean:
	rm -rf $(VENV)
