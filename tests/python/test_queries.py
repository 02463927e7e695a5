"""Queries over the archive from Python (issue 16): the session filters and
events across sessions, on the two complete airplane captures of conftest."""
import datetime

import grpc
import pytest


def test_session_filters(server, captures):
    c, ids = captures["client"], captures["ids"]
    s = c.session(ids[0])
    assert len(s.assembly_hash) == 16 and s.server_version
    assert s.mates_total == 4
    done = [i for i in ids[::-1] if c.session(i).mates_assembled == 4]
    assert done, "no capture assembled all four mates (a loaded machine? see conftest)"
    assert [x.id for x in c.sessions(complete=True)] == done
    same = c.sessions(assembly_hash=s.assembly_hash)
    assert set(ids) <= {x.id for x in same}
    assert all(x.assembly_hash == s.assembly_hash for x in same)
    assert c.sessions(assembly_hash="0000000000000000") == []
    assert c.sessions(min_mates=5) == []
    shortest = min(c.session(i).frame_count for i in ids)
    # (The bad-input tests' short sessions may be listed; the captures may not.)
    shorter = {x.id for x in c.sessions(max_duration_s=shortest * 0.02 - 0.02)}
    assert not shorter & set(ids)
    assert {x.id for x in c.sessions(min_duration_s=shortest * 0.02)} >= set(ids)
    with pytest.raises(grpc.RpcError) as e:
        c.sessions(min_duration_s=-1)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert e.value.details().startswith("min_duration_s: ")


def test_events_across_sessions(server, captures):
    c, ids = captures["client"], captures["ids"]
    hits = c.events(kinds=["assembled"], assembly="airplane")
    n = [c.session(i).mates_assembled for i in ids]  # 4 and 4 unless a mate was missed
    assert [h.session_id for h in hits] == [ids[0]] * n[0] + [ids[1]] * n[1]
    # The same events as each session's own, in the same order.
    for sid in ids:
        own = c.events(sid, kinds=["ASSEMBLED"])
        assert [h.event for h in hits if h.session_id == sid] == own
    assert len(c.events(kinds=["ASSEMBLED"], limit=3)) == 3
    t = [h.time.ToDatetime() for h in hits]
    assert t == sorted(t)
    middle = t[n[0]] - datetime.timedelta(microseconds=1)
    assert [h.session_id for h in c.events(kinds=["ASSEMBLED"], after=middle)] == [ids[1]] * n[1]
    assert c.events(kinds=["ASSEMBLED"], assembly="cube") == []
    with pytest.raises(grpc.RpcError) as e:
        c.events(kinds=[99])
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert e.value.details().startswith("kinds[0]: ")
