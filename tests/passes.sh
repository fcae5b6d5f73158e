#!/usr/bin/env bash
# The whole suite on SQLite and, side by side with it, the database tests on PostgreSQL.
#
# The two passes share nothing a test writes (each test makes its own database, ports, brokers
# and folders; the compile cache is only read), and much of each pass waits on workers,
# browsers and servers, so together they take little more than the longer one alone.
# Usage: tests/passes.sh POSTGRES_URL. SASSLAB_REQUIRE_POSTGRES=1 makes an unreachable server
# an error rather than a skip.
set -uo pipefail
venv=${VENV:-.venv}
postgres=$1

reachable() {
  "$venv/bin/python" -c "import sqlalchemy as s; s.create_engine('$postgres').connect().close()" 2>/dev/null
}

if ! reachable; then
  if [ -n "${SASSLAB_REQUIRE_POSTGRES:-}" ]; then
    echo "PostgreSQL at $postgres is not reachable" >&2
    exit 1
  fi
  echo "PostgreSQL not reachable at $postgres: database tests run on SQLite only"
  exec "$venv/bin/pytest"
fi

log=$(mktemp -t sasslab-postgres-pass.XXXXXX)
SASSLAB_TEST_DATABASE_URL=$postgres "$venv/bin/pytest" -m db -p no:cacheprovider >"$log" 2>&1 &
postgres_pass=$!
trap 'kill "$postgres_pass" 2>/dev/null; rm -f "$log"' EXIT

echo "the suite on SQLite (the database tests on PostgreSQL run alongside; their report follows)"
"$venv/bin/pytest"
sqlite_status=$?
wait "$postgres_pass"
postgres_status=$?
echo
echo "database tests on PostgreSQL ($postgres):"
cat "$log"
[ "$sqlite_status" = 0 ] && [ "$postgres_status" = 0 ]
