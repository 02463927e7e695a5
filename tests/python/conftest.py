"""Fixtures: a real democap-server on a free loopback port with a fresh SQLite
file, and two synthetic airplane demonstrations captured through the CLI
while a Python subscriber watches the first one live."""
import os
import re
import subprocess
import threading
import time

import pytest

import democap

SERVER = os.environ.get("DEMOCAP_SERVER_BIN", "build/server/rpc/democap-server")
CLI = os.environ.get("DEMOCAP_CLI_BIN", "build/clients/cli/democap")
SOURCE = os.environ.get("DEMOCAP_SOURCE_DIR", ".")


def run_cli(addr, *args, check=True):
    r = subprocess.run([CLI, *args, "--server", addr], capture_output=True, text=True,
                       timeout=120)
    if check and r.returncode != 0:
        raise AssertionError(f"democap {' '.join(args)}: exit {r.returncode}: {r.stderr}")
    return r


def start_server(d, env=None, db=None, extra=()):
    """A democap-server on a free loopback port with a fresh database in `d`
    (or `db`: a path or a postgresql:// URL) and `extra` flags; returns
    (process, address) once it says it is listening."""
    proc = subprocess.Popen(
        [SERVER, "--listen", "127.0.0.1:0", "--db", db or str(d / "democap.db"), "--catalog",
         os.path.join(SOURCE, "server/catalog"), "--workcells",
         os.path.join(SOURCE, "server/workcells"), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    addr = None
    for line in proc.stdout:  # waits on the server's own "listening on" line
        m = re.search(r"listening on (127\.0\.0\.1:\d+)", line)
        if m:
            addr = m.group(1)
            break
    assert addr, "democap-server exited before listening"
    threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()
    return proc, addr


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    d = tmp_path_factory.mktemp("democap")
    proc, addr = start_server(d)
    yield {"addr": addr, "dir": d}
    proc.terminate()
    assert proc.wait(timeout=30) == 0


@pytest.fixture(scope="session")
def captures(server):
    """Two ended airplane captures; the first one's live updates as the
    subscriber received them, each with its arrival time."""
    addr = server["addr"]
    ids = [run_cli(addr, "session", "new", "--assembly", "airplane", "--operator", f"op{i}",
                   "--name", f"demo {i}").stdout.strip() for i in range(2)]
    client = democap.connect(addr)
    updates = []
    first = threading.Event()

    def watch():
        for u in client.subscribe(ids[0], queue_size=1024, timeout_s=120):
            updates.append((time.monotonic(), u))
            first.set()
        first.set()

    watcher = threading.Thread(target=watch)
    watcher.start()
    assert first.wait(30), "no first update of the live session"
    # One after the other: two synthetic demonstrators at once on a loaded
    # machine make grasps late (the step timeout then gives up); speed 2 as
    # tests/synthetic.
    for sid in ids:
        run_cli(addr, "track", "--session", sid, "--source", "synthetic:airplane", "--speed", "2")
    for sid in ids:
        run_cli(addr, "session", "end", sid)
    watcher.join(timeout=60)
    assert not watcher.is_alive(), "the subscription did not end with the session"
    return {"ids": ids, "updates": updates, "client": client}
