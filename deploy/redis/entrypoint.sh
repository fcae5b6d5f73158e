#!/bin/sh
# Redis with its data on disk (an append-only file, fsynced every second), a password from a
# secret file, on REDIS_BIND:REDIS_PORT. The password goes in a private config file, not on
# the command line where any process could read it.
set -eu
: "${REDIS_BIND:=127.0.0.1}" "${REDIS_PORT:=6379}" "${REDIS_PASSWORD_FILE:=/run/secrets/redis_password}"
[ -s "$REDIS_PASSWORD_FILE" ] || { echo "no password in $REDIS_PASSWORD_FILE" >&2; exit 1; }
umask 077
config=/tmp/redis.conf
{
  echo "bind $REDIS_BIND"
  echo "port $REDIS_PORT"
  echo "dir /data"
  echo "appendonly yes"
  echo "appendfsync everysec"
  echo "requirepass $(cat "$REDIS_PASSWORD_FILE")"
} > "$config"
exec redis-server "$config"
