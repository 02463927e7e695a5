"""The CLI's global options (issue 16 item 5) through a real server."""
import os
import subprocess

from conftest import CLI, SERVER


def cli(*args, env=None):
    return subprocess.run([CLI, *args], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, **(env or {})))


def test_server_before_or_after_the_command_and_from_the_environment(server):
    addr = server["addr"]
    sid = cli("--server", addr, "session", "new", "--assembly", "airplane").stdout.strip()
    assert sid.isdigit()
    try:
        for args, env in [(["--server", addr, "session", "list"], None),
                          ([f"--server={addr}", "session", "list"], None),
                          (["session", "list", "--server", addr], None),
                          (["session", "list"], {"DEMOCAP_SERVER": addr})]:
            r = cli(*args, env=env)
            assert r.returncode == 0, (args, r.stderr)
            assert any(line.split()[0] == sid for line in r.stdout.splitlines()[1:]), r.stdout
        r = cli("--json", "--server", addr, "session", "show", sid)
        assert r.returncode == 0 and f'"id":"{sid}"' in r.stdout
        # The flag wins over the environment.
        r = cli("--server", addr, "session", "show", sid, env={"DEMOCAP_SERVER": "127.0.0.1:1"})
        assert r.returncode == 0, r.stderr
    finally:
        cli("--server", addr, "session", "end", sid)
    r = cli("session", "list", env={"DEMOCAP_SERVER": "127.0.0.1:1"})
    assert r.returncode == 1 and "cannot reach democap-server at 127.0.0.1:1" in r.stderr


def test_version_and_bad_global_options():
    r = cli("--version")
    assert r.returncode == 0 and r.stdout.startswith("democap 0.") and "democap.v1" in r.stdout
    r = subprocess.run([SERVER, "--version"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and r.stdout.startswith("democap-server 0.") and "democap.v1" in r.stdout
    r = cli("--bogus", "session", "list")
    assert r.returncode == 2 and "unknown global option '--bogus'" in r.stderr
    r = cli("--server")
    assert r.returncode == 2 and "--server: missing value" in r.stderr
    r = cli("--server", "127.0.0.1:1")
    assert r.returncode == 2 and "a command must follow" in r.stderr
