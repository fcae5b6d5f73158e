#!/bin/sh
# Serve TLS with the certificate in /etc/sasslab-tls (cert.pem, key.pem): the lab's own when it
# puts them there, else a self-signed one made at first start for SERVER_NAME and kept in the
# volume, so browsers are asked to trust it once.
set -eu
: "${SERVER_NAME:=localhost}" "${HTTPS_PORT:=443}" "${HTTP_PORT:=80}" "${WEB_PORT:=8000}"
tls=/etc/sasslab-tls
if [ ! -s "$tls/cert.pem" ] || [ ! -s "$tls/key.pem" ]; then
  mkdir -p "$tls"
  (umask 077 && openssl req -x509 -newkey rsa:2048 -nodes -days 825 -subj "/CN=$SERVER_NAME" \
    -addext "subjectAltName=DNS:$SERVER_NAME,DNS:localhost,IP:127.0.0.1" \
    -keyout "$tls/key.pem" -out "$tls/cert.pem" 2>/dev/null)
  echo "made a self-signed certificate for $SERVER_NAME in $tls"
fi
export SERVER_NAME HTTPS_PORT HTTP_PORT WEB_PORT
envsubst '${SERVER_NAME} ${HTTPS_PORT} ${HTTP_PORT} ${WEB_PORT}' \
  < /etc/nginx/sasslab.conf.template > /etc/nginx/nginx.conf
exec nginx -g "daemon off;"
