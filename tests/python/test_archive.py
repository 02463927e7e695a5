"""The archive serves what the station served (issue 18 item 4): the two
airplane captures of conftest, synced from the station's SQLite file to a real
PostgreSQL (tests/pg/pg_shell.cc, started here) by `democap sync`, then served
by an archive server (`democap-server --db postgresql://...`, no trackers).
`democap plan`, `democap export hdf5`, and the Python client's session, raw
frames, frame arrays, events and plan give the same results from both servers;
what may differ is the session's id (the archive assigns its own) and the
station fields the archive adds. Then the same through `--read-only` (an
archive replica's server)."""
import os
import subprocess

import h5py
import numpy as np
import pytest

import democap
from conftest import run_cli, start_server

PG = os.environ.get("DEMOCAP_PG_BIN", "build/tests/pg/democap-test-pg")
STATION = "station-py"


@pytest.fixture(scope="module")
def archive(server, captures, tmp_path_factory):
    if not os.path.exists(PG):
        pytest.skip(f"no {PG} (build target democap-test-pg)")
    pg = subprocess.Popen([PG], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    url = pg.stdout.readline().strip()
    if pg.poll() == 77 or url.startswith("SKIP"):
        pytest.skip(url)
    assert url.startswith("postgresql://"), url
    try:
        # The station's server keeps running: a sync reads its file on connections of its own.
        r = run_cli(server["addr"], "sync", "--db", str(server["dir"] / "democap.db"), "--to",
                    url, "--station", STATION)
        d = tmp_path_factory.mktemp("archive")
        procs = []
        addrs = []
        for extra in ((), ("--read-only",)):
            proc, addr = start_server(d, db=url, extra=extra)
            procs.append(proc)
            addrs.append(addr)
        client = democap.connect(addrs[0])
        ids = {}
        for s in client.sessions():
            if s.station == STATION:
                ids[str(s.station_session_id)] = s.id
        assert set(captures["ids"]) <= set(ids), (r.stderr, ids)
        yield {"addr": addrs[0], "replica": addrs[1], "client": client, "ids": ids,
               "dir": d, "sync": r.stderr + r.stdout}
        client.close()
        for proc in procs:
            proc.terminate()
            assert proc.wait(timeout=30) == 0
    finally:
        pg.stdin.close()
        pg.wait(timeout=60)


def same_session(station, archived, archive_id):
    """The archive's Session is the station's but for its id and station fields."""
    assert archived.id == archive_id
    assert archived.station == STATION
    assert str(archived.station_session_id) == station.id
    a = type(archived)()
    a.CopyFrom(archived)
    a.id = station.id
    a.ClearField("station")
    a.ClearField("station_session_id")
    assert a == station


def test_sessions_frames_arrays_and_events_equal_the_stations(captures, archive):
    c, a = captures["client"], archive["client"]
    for sid in captures["ids"]:
        aid = archive["ids"][sid]
        same_session(c.session(sid), a.session(aid), aid)
        here = [f.SerializeToString() for f in c.raw_frames(sid)]
        there = [f.SerializeToString() for f in a.raw_frames(aid)]
        assert len(here) == c.session(sid).frame_count > 100
        assert there == here
        x, y = c.frames(sid), a.frames(aid)
        assert sorted(x) == sorted(y)
        for k in x:
            assert np.array_equal(x[k], y[k], equal_nan=x[k].dtype.kind == "f"), k
        assert a.events(aid) == c.events(sid)
        assert len(a.events(aid, kinds=["ASSEMBLED"])) == c.session(sid).mates_assembled


def test_plan_equals_the_stations(server, captures, archive):
    c, a = captures["client"], archive["client"]
    for sid in captures["ids"]:
        aid = archive["ids"][sid]
        here, there = c.plan(sid), a.plan(aid)
        assert len(here.steps) == c.session(sid).mates_assembled
        if hasattr(there, "session_id"):
            there.session_id = here.session_id
        assert there == here
        # The CLI's JSON: the same but for the session id.
        files = []
        for addr, i in ((server["addr"], sid), (archive["addr"], aid)):
            path = archive["dir"] / f"plan-{addr.rsplit(':', 1)[1]}-{i}.json"
            run_cli(addr, "plan", i, "-o", str(path))
            files.append(path.read_text())
        assert files[1].replace(f'"{aid}"', f'"{sid}"') == files[0]


def h5_items(path):
    """Every dataset's values and every attribute of an HDF5 file, by name."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            for k, v in obj.attrs.items():
                out[f"{name}@{k}"] = v
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
        f.visititems(visit)
        for k, v in f.attrs.items():
            out[f"@{k}"] = v
    return out


def test_hdf5_export_equals_the_stations(server, captures, archive):
    ids = captures["ids"]
    paths = []
    for addr, sessions in ((server["addr"], ids), (archive["addr"],
                                                   [archive["ids"][s] for s in ids])):
        path = archive["dir"] / f"two-{addr.rsplit(':', 1)[1]}.hdf5"
        r = run_cli(addr, "export", "hdf5", *sessions, "-o", str(path))
        assert "wrote 2 demos" in r.stderr
        paths.append(path)
    here, there = h5_items(paths[0]), h5_items(paths[1])
    assert sorted(here) == sorted(there)
    assert len(here) > 40
    for i, sid in enumerate(ids):
        key = f"data/demo_{i}@session_id"
        assert here[key] == sid and there[key] == archive["ids"][sid]
        del here[key], there[key]
    for k in here:
        x, y = here[k], there[k]
        if isinstance(x, np.ndarray):
            assert x.shape == y.shape and x.dtype == y.dtype, k
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), k
        else:
            assert x == y, k


def test_a_read_only_archive_server_serves_the_same_and_refuses_to_create(captures, archive):
    import grpc
    a = archive["client"]
    with democap.connect(archive["replica"]) as r:
        for sid in captures["ids"]:
            aid = archive["ids"][sid]
            assert r.session(aid) == a.session(aid)
            assert [f.SerializeToString() for f in r.raw_frames(aid)] == \
                [f.SerializeToString() for f in a.raw_frames(aid)]
            assert r.plan(aid) == a.plan(aid)
        new = run_cli(archive["replica"], "session", "new", "--assembly", "airplane", check=False)
        assert new.returncode == 1
        assert "FAILED_PRECONDITION" in new.stderr and "--read-only" in new.stderr, new.stderr
        with pytest.raises(grpc.RpcError) as e:
            r.session("999999")
        assert e.value.code() == grpc.StatusCode.NOT_FOUND
