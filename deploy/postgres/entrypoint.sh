#!/bin/sh
# First start: make the cluster, the platform's role (password from a secret file) and its
# database. Every start: serve on POSTGRES_LISTEN:POSTGRES_PORT.
set -eu
: "${POSTGRES_USER:=sasslab}" "${POSTGRES_DB:=sasslab}" "${POSTGRES_PORT:=5432}" "${POSTGRES_LISTEN:=127.0.0.1}"
: "${POSTGRES_PASSWORD_FILE:=/run/secrets/postgres_password}"

if [ ! -s "$PGDATA/PG_VERSION" ]; then
  [ -s "$POSTGRES_PASSWORD_FILE" ] || { echo "no password in $POSTGRES_PASSWORD_FILE" >&2; exit 1; }
  initdb -D "$PGDATA" --username=postgres --auth-local=peer --auth-host=scram-sha-256 \
    --encoding=UTF8 --locale=C.UTF-8
  echo "host all all all scram-sha-256" >> "$PGDATA/pg_hba.conf"
  pg_ctl -D "$PGDATA" -o "-c listen_addresses='' -c unix_socket_directories=/tmp" -w start
  psql -h /tmp -U postgres -v ON_ERROR_STOP=1 -v user="$POSTGRES_USER" -v db="$POSTGRES_DB" \
    -v password="$(cat "$POSTGRES_PASSWORD_FILE")" <<'SQL'
CREATE ROLE :"user" LOGIN PASSWORD :'password';
CREATE DATABASE :"db" OWNER :"user";
SQL
  pg_ctl -D "$PGDATA" -m fast -w stop
fi
exec postgres -D "$PGDATA" -c listen_addresses="$POSTGRES_LISTEN" -c port="$POSTGRES_PORT" \
  -c unix_socket_directories=/tmp
