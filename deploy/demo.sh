#!/usr/bin/env bash
# The main job: a real capture on the embedded SQLite default.
# Installs the packages, builds, starts democap-server on ./democap.db, creates
# an airplane session, streams the synthetic demonstrator into it (two scripted
# Leap-model hands assemble the airplane and drive its bolt with the
# screwdriver) while the terminal viewer watches, ends it, lists the stored
# sessions, shows the session, exports its CSV and its assembly plan.
# Builds only what it runs: the server and the client (the catalog is read from
# server/catalog; no tests, benchmarks or web assets; deploy/test.sh builds all).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh --no-browsers
bash deploy/build.sh democap-server democap
bin=build
# The hand source: the synthetic demonstrator assembling the airplane, or e.g.
# DEMOCAP_SOURCE=leap-json:tests/data/leap/confidence2.json a real Leap
# Motion recording (hands only: it assembles nothing).
source=${DEMOCAP_SOURCE:-synthetic:airplane}

"$bin/server/rpc/democap-server" --db democap.db &
server=$!
trap 'kill $server 2>/dev/null; wait $server 2>/dev/null' EXIT
for _ in $(seq 50); do "$bin/clients/cli/democap" session list >/dev/null 2>&1 && break; sleep 0.1; done

cli="$bin/clients/cli/democap"
id=$("$cli" session new --assembly airplane --name demo --operator "$(whoami)")
echo "== session $id created; streaming $source"
"$cli" view --session "$id" &
viewer=$!
"$cli" track --session "$id" --source "$source" --speed 2 || echo "demo: the tracker stopped early (see above); the session is still stored"
sleep 0.3
"$cli" session end "$id" >/dev/null
wait $viewer || true
echo "== stored sessions"
"$cli" session list --limit 5
echo "== session $id"
"$cli" session show "$id"
"$cli" export csv "$id" -o "session-$id.csv"
echo "== CSV: $(wc -l < "session-$id.csv") lines (header + one row per frame) in session-$id.csv"
if "$cli" plan "$id" -o "plan-$id.json"; then
  echo "== assembly plan (order, grasps, fine motion, screwing) in plan-$id.json"
fi
