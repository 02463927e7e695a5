"""TLS and tokens through the real binaries (issue 15 items 1-3): a lab CA
from deploy/make-lab-ca.sh, tokens from `democap-server token add`, and the
`democap` CLI and Python client with --tls-ca/--token (and the env vars)."""
import os
import re
import signal
import subprocess
import threading
import time

import grpc
import pytest

import democap
from conftest import CLI, SERVER, SOURCE
from democap.v1 import session_pb2


def token_add(tokens, name, role, *extra):
    r = subprocess.run([SERVER, "token", "add", name, "--role", role, "--tokens", str(tokens),
                        *extra], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    token = r.stdout.strip()
    assert token.startswith(name + ".") and len(token) == len(name) + 1 + 64
    return token


@pytest.fixture(scope="module")
def secure(tmp_path_factory):
    d = tmp_path_factory.mktemp("secure")
    subprocess.run(["bash", os.path.join(SOURCE, "deploy/make-lab-ca.sh"), str(d / "tls")],
                   check=True, capture_output=True, timeout=60)
    tokens = d / "tokens"
    t = {role: token_add(tokens, f"{role}1", role) for role in ("viewer", "operator", "admin")}
    assert oct(tokens.stat().st_mode & 0o777) == "0o600"
    r = subprocess.run([SERVER, "token", "list", "--tokens", str(tokens)], capture_output=True,
                       text=True, timeout=30)
    assert r.stdout.split("\n")[0] == "viewer1 viewer *", r.stdout
    assert t["viewer"].split(".")[1] not in tokens.read_text()
    proc = subprocess.Popen(
        [SERVER, "--listen", "127.0.0.1:0", "--db", str(d / "democap.db"), "--catalog", "",
         "--tls-cert", str(d / "tls/server.pem"), "--tls-key", str(d / "tls/server.key"),
         "--tokens", str(tokens)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    addr = None
    for line in proc.stdout:
        m = re.search(r"listening on (127\.0\.0\.1:\d+)", line)
        if m:
            addr = m.group(1)
            break
    assert addr, "democap-server exited before listening"
    threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()
    yield {"addr": addr, "ca": str(d / "tls/ca.pem"), "tokens": t, "dir": d, "proc": proc,
           "tokens_file": tokens}
    proc.terminate()
    assert proc.wait(timeout=30) == 0


def cli(secure, *args, token=None, env=None):
    e = dict(os.environ, DEMOCAP_SERVER=secure["addr"], DEMOCAP_TLS_CA=secure["ca"])
    e.pop("DEMOCAP_TOKEN", None)
    e.update(env or {})
    extra = ["--token", token] if token else []
    return subprocess.run([CLI, *extra, *args], capture_output=True, text=True, timeout=60, env=e)


def test_cli_roles_audit_and_delete(secure):
    t = secure["tokens"]
    r = cli(secure, "session", "list")
    assert r.returncode == 1 and "UNAUTHENTICATED" in r.stderr, r.stderr
    sid = cli(secure, "session", "new", token=t["operator"]).stdout.strip()
    assert sid.isdigit()
    # The token from the environment; a viewer may not end it.
    r = cli(secure, "session", "end", sid, env={"DEMOCAP_TOKEN": t["viewer"]})
    assert r.returncode == 1 and "PERMISSION_DENIED" in r.stderr and "operator" in r.stderr
    assert cli(secure, "session", "end", sid, token=t["operator"]).returncode == 0
    r = cli(secure, "session", "delete", sid, token=t["operator"])
    assert r.returncode == 1 and "needs role admin" in r.stderr, r.stderr
    r = cli(secure, "session", "delete", sid, token=t["admin"])
    assert r.returncode == 0 and f"session {sid} deleted" in r.stdout, r.stderr
    # Deleted: left out of the list unless --deleted; show says when.
    r = cli(secure, "session", "list", token=t["viewer"])
    assert r.returncode == 0 and f"\n{sid} " not in r.stdout, r.stdout
    r = cli(secure, "session", "list", "--deleted", token=t["viewer"])
    assert r.returncode == 0 and f"\n{sid} " in r.stdout and "[deleted 20" in r.stdout, r.stdout
    r = cli(secure, "session", "show", sid, token=t["viewer"])
    assert r.returncode == 0 and "\ndeleted:    20" in r.stdout and "frames:     0 " in r.stdout, r.stdout
    r = cli(secure, "audit", "--json", token=t["admin"])
    assert r.returncode == 0, r.stderr
    actions = r.stdout.splitlines()
    assert len(actions) == 3, r.stdout
    assert '"action":"delete"' in actions[0] and '"principal":"admin1"' in actions[0]
    assert '"action":"end"' in actions[1] and '"principal":"operator1"' in actions[1]
    assert '"action":"create"' in actions[2]
    # A token without TLS is a usage error, before anything is sent.
    r = cli(secure, "session", "list", token=t["viewer"], env={"DEMOCAP_TLS_CA": ""})
    assert r.returncode == 2 and "--token needs TLS" in r.stderr, r.stderr


def test_python_client_with_token(secure):
    c = democap.connect(secure["addr"], tls_ca=secure["ca"], token=secure["tokens"]["viewer"])
    c._sessions.ListSessions(session_pb2.ListSessionsRequest(), timeout=10)
    bare = democap.Client(secure["addr"], tls_ca=secure["ca"])
    with pytest.raises(grpc.RpcError) as e:
        bare._sessions.ListSessions(session_pb2.ListSessionsRequest(), timeout=10)
    assert e.value.code() == grpc.StatusCode.UNAUTHENTICATED
    with pytest.raises(ValueError):
        democap.Client(secure["addr"], token="x.y", tls_ca=None)


def test_sighup_reloads_the_tokens_file(secure):
    """SIGHUP: a token added to the file is accepted without a restart."""
    late = token_add(secure["tokens_file"], "late1", "viewer")
    r = cli(secure, "session", "list", token=late)
    assert r.returncode == 1 and "UNAUTHENTICATED" in r.stderr, r.stderr
    secure["proc"].send_signal(signal.SIGHUP)
    # The reload is asynchronous: poll the observable answer, bounded.
    deadline = time.monotonic() + 10
    while True:
        r = cli(secure, "session", "list", token=late)
        if r.returncode == 0 or time.monotonic() > deadline:
            break
    assert r.returncode == 0, r.stderr
    assert secure["proc"].poll() is None, "SIGHUP must not stop the server"
