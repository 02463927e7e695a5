#!/usr/bin/env bash
# install_test.sh BUILD_DIR SOURCE_DIR: installs BUILD_DIR into a temporary
# prefix, checks the installed tree, runs the ExecStart line of
# deploy/democap-server.service (its /opt/democap the prefix, its state
# directory %S a temporary one, --listen on a free loopback port), asks the
# installed client for the sessions and the assemblies (airplane from the
# installed catalog), has the installed client serve the installed web assets,
# and stops the server with SIGTERM (exit status 0 expected).
set -euo pipefail
build=$1
src=$2
tmp=$(mktemp -d)
server=
web=
cleanup() {
  for p in $web $server; do kill "$p" 2>/dev/null && wait "$p" 2>/dev/null || true; done
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  for f in "$tmp"/*.log; do [[ -f $f ]] && { echo "--- $f" >&2; cat "$f" >&2; }; done
  exit 1
}
# Polls (up to 30 s) until FILE has a line matching REGEX while PID lives.
wait_for_line() {
  local file=$1 regex=$2 pid=$3
  for _ in $(seq 300); do
    grep -q -- "$regex" "$file" 2>/dev/null && return 0
    kill -0 "$pid" 2>/dev/null || fail "process $pid exited before '$regex' in $file"
    sleep 0.1
  done
  fail "no '$regex' in $file after 30 s"
}

prefix=$tmp/prefix
cmake --install "$build" --prefix "$prefix" >"$tmp/install.log" 2>&1 || fail "cmake --install"
for f in bin/democap-server bin/democap etc/democap-server.conf \
  share/democap/catalog/airplane/assembly.textproto share/democap/catalog/airplane/bolt.obj \
  share/democap/web/index.html share/democap/web/vendor/three/build/three.module.js; do
  [[ -e $prefix/$f ]] || fail "not installed: $f"
done
[[ ! -e $prefix/share/democap/catalog/tools ]] || fail "the catalog's mesh tools were installed"

# The unit as written, moved under the temporary prefix and state directory.
unit=$src/deploy/democap-server.service
state=$tmp/state
mkdir -p "$state/democap"
subst() { sed -e "s|/opt/democap|$prefix|g" -e "s|%S|$state|g" <<<"$1"; }
workdir=$(subst "$(sed -n 's/^WorkingDirectory=//p' "$unit")")
exec_start=$(subst "$(sed -n 's/^ExecStart=//p' "$unit")")
[[ -n $exec_start && -d $workdir ]] || fail "the unit's WorkingDirectory '$workdir' or ExecStart"
read -r -a argv <<<"$exec_start"
(cd "$workdir" && exec "${argv[@]}" --listen 127.0.0.1:0) >"$tmp/server.log" 2>&1 &
server=$!
wait_for_line "$tmp/server.log" "listening on 127.0.0.1:[0-9]" "$server"
addr=$(grep -o "listening on 127.0.0.1:[0-9]*" "$tmp/server.log" | head -1 | cut -d' ' -f3)
grep -q "catalog $prefix/share/democap/catalog" "$tmp/server.log" ||
  fail "the installed server did not take the installed catalog"
[[ -f $state/democap/democap.db ]] || fail "no database in the state directory"

cli=$prefix/bin/democap
"$cli" session list --server "$addr" >"$tmp/sessions.log" 2>&1 || fail "democap session list"
"$cli" assembly list --server "$addr" >"$tmp/assemblies.log" 2>&1 || fail "democap assembly list"
grep -q "^airplane " "$tmp/assemblies.log" || fail "airplane not in democap assembly list"

"$cli" view --web 127.0.0.1:0 --server "$addr" >"$tmp/web.log" 2>&1 &
web=$!
wait_for_line "$tmp/web.log" "web viewer at" "$web"
grep -q "assets $prefix/share/democap/web)" "$tmp/web.log" ||
  fail "the installed client did not serve the installed web assets"
kill -TERM "$web"
wait "$web" || fail "democap view --web exited with $? on SIGTERM"
web=

kill -TERM "$server"
wait "$server" || fail "democap-server exited with $? on SIGTERM"
server=
echo "install_test: installed into a temporary prefix; server at $addr listed $(grep -c . "$tmp/assemblies.log") assemblies"
