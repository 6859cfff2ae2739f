#!/bin/sh
# Serves a folder with a real nginx as static files (byte ranges, keep-alive), in the
# foreground, for tests and benchmarks: nginx_serve.sh ROOT WORKDIR PORT [WORKERS]
#   ROOT     the folder served at http://127.0.0.1:PORT/ (ROOT/norange/ is served without
#            Range support, as a server that answers 200 with the whole file)
#   WORKDIR  where the config, pid, logs and temp folders go (created)
# nginx runs with `daemon off` until it gets SIGTERM (fast) or SIGQUIT (graceful). Run as
# root, it drops to the unprivileged user nobody first (WORKDIR and ROOT are made readable).
set -eu
[ $# -ge 3 ] || { echo "usage: $0 ROOT WORKDIR PORT [WORKERS]" >&2; exit 1; }
root=$(cd "$1" && pwd)
mkdir -p "$2"
work=$(cd "$2" && pwd)
port=$3
workers=${4:-1}
nginx=$(command -v nginx || echo /usr/sbin/nginx)
[ -x "$nginx" ] || { echo "nginx_serve: nginx is not installed (scripts/setup.sh installs it)" >&2; exit 2; }
mkdir -p "$work/tmp"
cat > "$work/nginx.conf" <<CONF
daemon off;
master_process on;
worker_processes $workers;
pid $work/nginx.pid;
error_log $work/error.log warn;
events { worker_connections 4096; }
http {
  access_log off;
  client_body_temp_path $work/tmp/body;
  proxy_temp_path $work/tmp/proxy;
  fastcgi_temp_path $work/tmp/fastcgi;
  uwsgi_temp_path $work/tmp/uwsgi;
  scgi_temp_path $work/tmp/scgi;
  default_type application/octet-stream;
  # The web viewer's page: browsers run module scripts and stream-compile WebAssembly only
  # with these types.
  types {
    text/html html;
    text/css css;
    text/javascript js mjs;
    application/wasm wasm;
    application/json json;
    image/png png;
    model/gltf-binary glb;
  }
  # The web viewer's site (web/build_site.mjs): a file named by a hash of its content never
  # changes, so browsers keep it without asking again; index.html they revalidate. Each has a
  # gzip copy beside it, sent to a browser that takes gzip.
  map \$uri \$page_cache_control {
    "~-[0-9A-Z]{8}\.(js|css|wasm)\$" "public, max-age=31536000, immutable";
    default "no-cache";
  }
  sendfile on;
  keepalive_requests 100000;
  keepalive_timeout 60s;
  server {
    listen 127.0.0.1:$port backlog=4096;
    root $root;
    location /norange/ { max_ranges 0; }
    location ~ \.(html|js|css|wasm)\$ {
      gzip_static on;
      add_header Cache-Control \$page_cache_control;
    }
  }
}
CONF
if [ "$(id -u)" -eq 0 ]; then
  chown -R 65534:65534 "$work"
  chmod -R a+rX "$root"
  exec setpriv --reuid=65534 --regid=65534 --clear-groups "$nginx" -p "$work" -c "$work/nginx.conf" -e "$work/error.log"
fi
exec "$nginx" -p "$work" -c "$work/nginx.conf" -e "$work/error.log"
