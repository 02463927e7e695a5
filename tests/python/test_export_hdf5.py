"""HDF5 export and the Python client against a real server (conftest.py)."""
import json
import os
import subprocess

import grpc
import h5py
import numpy as np
import pytest

import democap
from conftest import run_cli, start_server
from democap.v1 import scene_pb2, session_pb2


@pytest.fixture(scope="module")
def exported(server, captures):
    path = server["dir"] / "two.hdf5"
    r = run_cli(server["addr"], "export", "hdf5", *captures["ids"], "-o", str(path))
    assert "wrote 2 demos" in r.stderr
    with h5py.File(path, "r") as f:
        yield f


def test_two_demos_with_their_samples(captures, exported):
    c = captures["client"]
    assert sorted(exported["data"].keys()) == ["demo_0", "demo_1"]
    total = 0
    for i, sid in enumerate(captures["ids"]):
        demo = exported[f"data/demo_{i}"]
        stored = c.session(sid).frame_count
        assert stored > 100
        assert demo.attrs["num_samples"] == stored
        assert demo.attrs["session_id"] == sid
        assert demo.attrs["operator"] == f"op{i}"
        # The hash the session was captured with (issue 16 item 1), not only the catalog's now.
        assert demo.attrs["captured_assembly_hash"] == c.session(sid).assembly_hash != ""
        for name in ("actions", "rewards", "dones", "obs/time_s", "obs/right_palm_pos"):
            assert demo[name].shape[0] == stored, name
        assert demo["obs/right_palm_pos"].compression == "gzip"
        assert demo["obs/right_palm_pos"].chunks[0] == 1024
        total += stored
    assert exported["data"].attrs["total"] == total
    env = json.loads(exported["data"].attrs["env_args"])
    kwargs = env["env_kwargs"]
    assert kwargs["assembly"] == "airplane" and kwargs["tick_rate_hz"] == 50
    # Request text fields are bytes (server-side UTF-8 checks, docs/ARCHITECTURE.md).
    assembly = c._sessions.GetAssembly(session_pb2.GetAssemblyRequest(name=b"airplane"))
    assert kwargs["assembly_content_hash"] == assembly.content_hash != ""
    assert [m["name"] for m in kwargs["mates"]] == list(assembly.mates)
    assert sorted(exported["mask/complete"][:].tolist()) == [b"demo_0", b"demo_1"]
    # floor(2 * 0.1) = 0 valid demos by default.
    assert sorted(exported["mask/train"][:].tolist()) == [b"demo_0", b"demo_1"]
    assert exported["mask/valid"].shape == (0,)


def test_palms_equal_get_frames(captures, exported):
    c = captures["client"]
    for i, sid in enumerate(captures["ids"]):
        frames = list(c.raw_frames(sid))
        obs = exported[f"data/demo_{i}/obs"]
        pos = obs["right_palm_pos"][:]
        expect = np.full_like(pos, np.nan)
        for t, f in enumerate(frames):
            for hs in f.hands:
                if hs.hand.side == 2:
                    p = hs.hand.palm_position_m
                    expect[t] = (p.x, p.y, p.z)
        assert obs["right_present"][:].sum() > 200  # the demonstrator's right hand
        seen = ~np.isnan(expect[:, 0])
        assert np.array_equal(seen, obs["right_present"][:] == 1)
        assert np.max(np.abs(pos[seen] - expect[seen])) <= 1e-9
        assert np.array_equal(obs["tick"][:], [f.tick for f in frames])


def test_rewards_and_dones_from_assembled(captures, exported):
    c = captures["client"]
    for i, sid in enumerate(captures["ids"]):
        demo = exported[f"data/demo_{i}"]
        ticks = demo["obs/tick"][:]
        assembled = c.events(sid, ["ASSEMBLED"])
        assert len(assembled) == 4  # the airplane's mates
        last = max(e.tick for e in assembled)
        dones = demo["dones"][:]
        assert np.array_equal(dones == 1, ticks >= last)
        assert dones[np.searchsorted(ticks, last) - 1] == 0
        rewards = demo["rewards"][:]
        assert rewards.sum() == 4
        assert sorted(ticks[rewards > 0].tolist()) == sorted({e.tick for e in assembled})


def test_actions_are_next_palm_poses(exported):
    demo = exported["data/demo_0"]
    pos, quat = demo["obs/right_palm_pos"][:], demo["obs/right_palm_quat"][:]
    act = demo["actions"][:]
    both = (demo["obs/right_present"][:-1] == 1) & (demo["obs/right_present"][1:] == 1)
    assert np.array_equal(act[:-1][both, 7:10], pos[1:][both])
    assert np.array_equal(act[:-1][both, 10:14], quat[1:][both])
    # An absent hand holds its last pose: the session outlives the tracker.
    last = np.nonzero(demo["obs/right_present"][:])[0][-1]
    assert last < len(pos) - 1
    assert np.array_equal(act[last:, 7:10], np.broadcast_to(pos[last], (len(pos) - last, 3)))
    assert np.all(act[:, :3] == 0) and np.all(act[:, 3] == 1)  # no left hand: origin, identity


def test_client_frames_equal_hdf5(captures, exported):
    c = captures["client"]
    for i, sid in enumerate(captures["ids"]):
        arrays = c.frames(sid)  # GetFrameArrays' columns
        from_messages = c.frames_from_messages(sid)  # Python over GetFrames' Frames
        obs = exported[f"data/demo_{i}/obs"]
        assert set(arrays) == set(obs.keys()) == set(from_messages)
        for k in democap.OBS_KEYS:
            h = obs[k][:]
            for a in (arrays[k], from_messages[k]):
                assert h.dtype == a.dtype and h.shape == a.shape, k
                assert np.array_equal(h, a, equal_nan=True), k
    part = c.frames(captures["ids"][0], from_tick=100, to_tick=1199)
    assert part["tick"][0] == 100 and part["tick"][-1] == 1199 and len(part["tick"]) == 1100


def test_python_export_equals_cli_export(server, captures, exported):
    path = server["dir"] / "py.hdf5"
    info = captures["client"].export_hdf5(captures["ids"], path, valid_fraction=0.5, seed=7)
    assert info["demos"] == 2 and info["bytes"] == os.path.getsize(path)
    with h5py.File(path, "r") as f:
        assert f["mask/valid"].shape == (1,) and f["mask/train"].shape == (1,)
        for k in ("obs/part_pos", "obs/grasped_by", "actions"):
            assert np.array_equal(f["data/demo_1/" + k][:], exported["data/demo_1/" + k][:],
                                  equal_nan=True)
    # The split is a function of the seed and the ids, not of their order.
    again = captures["client"].export_hdf5(captures["ids"][::-1], server["dir"] / "rev.hdf5",
                                           valid_fraction=0.5, seed=7)
    with h5py.File(path, "r") as a, h5py.File(server["dir"] / "rev.hdf5", "r") as b:
        sid = lambda f, key: [f["data/" + n.decode()].attrs["session_id"] for n in f[key][:]]
        assert sid(a, "mask/valid") == sid(b, "mask/valid")
    assert again["demos"] == 2


def test_subscribe_sees_50_updates_per_second_and_the_end(captures):
    updates = captures["updates"]
    assert len(updates) > 200
    (t0, u0), (t1, u1) = updates[0], updates[-1]
    ticks = u1.frame.tick - u0.frame.tick
    assert u1.dropped_total == 0
    assert len(updates) == ticks + 1  # every tick, none dropped
    rate = (len(updates) - 1) / (t1 - t0)
    assert 40 <= rate <= 60, rate
    assert u1.session_status == session_pb2.SESSION_STATUS_ENDED
    assert all(u.session_status != session_pb2.SESSION_STATUS_ENDED for _, u in updates[:-1])


def test_bad_input(server, captures, tmp_path):
    addr, c = server["addr"], captures["client"]
    live = run_cli(addr, "session", "new", "--assembly", "airplane").stdout.strip()
    out = tmp_path / "bad.hdf5"
    cases = [
        (["999999"], "NOT_FOUND: session_ids[0]: session 999999 does not exist"),
        ([captures["ids"][0], live], f"FAILED_PRECONDITION: session_ids[1]: session {live} is live"),
        (["abc"], "INVALID_ARGUMENT: session_ids[0]: 'abc' is not a session id"),
        ([captures["ids"][0]] * 2, "INVALID_ARGUMENT: session_ids[1]: session"),
    ]
    for ids, message in cases:
        r = run_cli(addr, "export", "hdf5", *ids, "-o", str(out), check=False)
        assert r.returncode == 1 and message in r.stderr, (ids, r.stderr)
        assert not out.exists() and not (tmp_path / "bad.hdf5.part").exists()
    r = run_cli(addr, "export", "hdf5", captures["ids"][0], "-o",
                str(tmp_path / "missing-dir" / "x.hdf5"), check=False)
    assert r.returncode == 1 and "cannot write" in r.stderr and "No such file" in r.stderr
    r = run_cli(addr, "export", "hdf5", "-o", str(out), check=False)
    assert r.returncode == 2
    r = run_cli(addr, "export", "hdf5", captures["ids"][0], "-o", str(out), "--valid-fraction",
                "1", check=False)
    assert r.returncode == 1 and "INVALID_ARGUMENT: valid_fraction" in r.stderr
    with pytest.raises(grpc.RpcError) as e:
        c.export_hdf5([live], out)
    assert e.value.code() == grpc.StatusCode.FAILED_PRECONDITION
    assert not out.exists() and not (tmp_path / "bad.hdf5.part").exists()
    with pytest.raises(grpc.RpcError) as e:
        c.frames("999999")
    assert e.value.code() == grpc.StatusCode.NOT_FOUND
    with pytest.raises(grpc.RpcError) as e:
        c.frames(captures["ids"][0], from_tick=10, to_tick=5)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert "to_tick: before from_tick" in e.value.details()
    run_cli(addr, "session", "end", live)


def test_server_side_failure_leaves_no_file(tmp_path):
    """The server cannot create its temporary file (TMPDIR missing): INTERNAL
    naming the cause, and nothing at the output path."""
    env = dict(os.environ, TMPDIR=str(tmp_path / "no-such-dir"))
    proc, addr = start_server(tmp_path, env)
    try:
        sid = run_cli(addr, "session", "new", "--assembly", "airplane").stdout.strip()
        run_cli(addr, "session", "end", sid)
        out = tmp_path / "x.hdf5"
        r = run_cli(addr, "export", "hdf5", sid, "-o", str(out), check=False)
        assert r.returncode == 1, r.stderr
        assert "INTERNAL: cannot create a temporary file like" in r.stderr
        assert not out.exists() and not (tmp_path / "x.hdf5.part").exists()
    finally:
        proc.terminate()
        assert proc.wait(timeout=30) == 0
