#!/bin/bash
# tests/bench/rss_sessions.sh [BUILD_DIR]: a democap-server's RSS before,
# with 200 hands-only sessions (democap-loadgen: a tracker and a viewer each)
# and after they ended (docs/security.md "Memory"). Not a test: prints figures.
# SECS (default 15) is how long the sessions stream, LOGLEVEL the server's.
set -u
SRC=$(cd "$(dirname "$0")/../.." && pwd)
B=${1:-$SRC/build}
D=$(mktemp -d)
PORT=$((52000 + RANDOM % 1000))
$B/server/rpc/democap-server --listen 127.0.0.1:$PORT --db $D/d.db --catalog $SRC/server/catalog \
  --tick-threads 8 --tick-budget 1 --max-sessions 0 --log-level ${LOGLEVEL:-warn} > $D/server.log 2>&1 &
SP=$!
sleep 2
rss() { awk '/VmRSS/{print $2}' /proc/$SP/status; }
echo "before_kb $(rss)"
$B/tests/bench/democap-loadgen --server 127.0.0.1:$PORT --server-pid $SP --sessions 200 --seconds ${SECS:-15} > $D/loadgen.log 2>&1 &
LP=$!
max=0
while kill -0 $LP 2>/dev/null; do r=$(rss); ((r > max)) && max=$r; sleep 0.5; done
echo "with200_max_kb $max"
for t in 1 5 10; do sleep $([ $t = 1 ] && echo 1 || echo 4.5); echo "after_${t}s_kb $(rss)"; done
grep -iE "sessions|rss|error|refused" $D/loadgen.log | head -8
kill $SP; wait $SP 2>/dev/null
grep malloc_trim $D/server.log
rm -rf "$D"
