#!/usr/bin/env bash
# Installs colonsim as a systemd service on this machine (Debian bookworm, as root):
#   /usr/local/bin/colonsim                      the binary (deploy/build.sh, or --binary PATH)
#   /usr/local/share/colonsim/web_static        the dashboard (the OpenAPI document is built in)
#   /usr/local/share/doc/colonsim/deploy.md
#   /usr/lib/sysusers.d/colonsim.conf            the static "colonsim" system user
#   /etc/systemd/system/colonsim.service         the unit (database in /var/lib/colonsim)
# then creates the user, reloads systemd and enables and starts the unit.
#
#   deploy/install-systemd.sh [--root DIR] [--no-start] [--binary PATH]
#
# --root DIR installs into DIR as a staging tree and skips user creation and systemctl (used to
# check the unit offline with systemd-analyze). Idempotent: re-running upgrades in place and
# restarts the service.
set -euo pipefail

ROOT=""
START=1
BIN=""
need_value() { [ $# -ge 2 ] || { echo "install-systemd: $1 needs a value" >&2; exit 2; }; }
while [ $# -gt 0 ]; do
  case "$1" in
    --root) need_value "$@"; ROOT="$(realpath -m "$2")"; shift 2 ;;
    --no-start) START=0; shift ;;
    --binary) need_value "$@"; BIN="$(realpath -m "$2")"; shift 2 ;;
    -h | --help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "install-systemd: unknown argument $1" >&2; exit 2 ;;
  esac
done
cd "$(dirname "$0")/.."  # after the arguments: relative --root / --binary are the caller's

if [ -z "$ROOT" ] && [ "$(id -u)" -ne 0 ]; then
  echo "install-systemd: run as root" >&2
  exit 1
fi
if [ -n "$BIN" ]; then
  [ -x "$BIN" ] || { echo "install-systemd: --binary $BIN is not an executable file" >&2; exit 2; }
else
  # Always (re)build: the build is incremental, and an upgrade must not install a stale binary.
  ./deploy/install-deps.sh
  ./deploy/build.sh
  BIN="$(realpath "${COLONSIM_BUILD_DIR:-build}/bin/colonsim")"
fi

install -d "$ROOT/usr/local/bin" "$ROOT/usr/local/share/colonsim" \
  "$ROOT/usr/local/share/doc/colonsim" "$ROOT/usr/lib/sysusers.d" "$ROOT/etc/systemd/system"
# Replace the binary atomically so a running daemon keeps its old inode until restart.
install -m 0755 "$BIN" "$ROOT/usr/local/bin/.colonsim.new"
mv -f "$ROOT/usr/local/bin/.colonsim.new" "$ROOT/usr/local/bin/colonsim"
rm -rf "$ROOT/usr/local/share/colonsim/web_static"
cp -r web_static "$ROOT/usr/local/share/colonsim/web_static"
[ -f docs/deploy.md ] && install -m 0644 docs/deploy.md "$ROOT/usr/local/share/doc/colonsim/deploy.md"
install -m 0644 deploy/systemd/colonsim.sysusers "$ROOT/usr/lib/sysusers.d/colonsim.conf"
install -m 0644 deploy/systemd/colonsim.service "$ROOT/etc/systemd/system/colonsim.service"

if [ -n "$ROOT" ]; then
  echo "install-systemd: staged into $ROOT (no user created, systemd not touched)" >&2
  exit 0
fi

if command -v systemd-sysusers >/dev/null; then
  systemd-sysusers /usr/lib/sysusers.d/colonsim.conf
elif ! id colonsim >/dev/null 2>&1; then
  useradd --system --home-dir /var/lib/colonsim --no-create-home --shell /usr/sbin/nologin colonsim
fi

if [ ! -d /run/systemd/system ]; then
  echo "install-systemd: systemd is not running here; files are installed, start it on a systemd host" >&2
  exit 0
fi
systemctl daemon-reload
if [ "$START" -eq 1 ]; then
  systemctl enable colonsim.service
  systemctl restart colonsim.service
  # Type=simple: restart returns once the process exists, so wait for the API to answer.
  # The effective ExecStart (a drop-in may change the port).
  port="$(systemctl show colonsim.service -p ExecStart --value | sed -n 's/.*--port \([0-9]*\).*/\1/p' | head -1)"
  for _ in $(seq 1 100); do
    curl -fsS -m 1 "http://127.0.0.1:${port:-8080}/api/v1/health" >/dev/null 2>&1 && break
    sleep 0.1
  done
  if ! curl -fsS -m 1 "http://127.0.0.1:${port:-8080}/api/v1/health" >/dev/null 2>&1; then
    echo "install-systemd: colonsim.service does not answer on port ${port:-8080} after 10 s:" >&2
    journalctl -u colonsim.service -n 20 --no-pager >&2 || true
    exit 1
  fi
  systemctl --no-pager --lines=5 status colonsim.service || true
else
  echo "install-systemd: installed; start with: systemctl enable --now colonsim" >&2
fi
