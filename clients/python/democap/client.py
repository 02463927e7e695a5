"""democap.connect(addr) -> Client: the archive, live sessions and the HDF5
export over gRPC (the stubs generated from proto/ into democap/v1/)."""
import os

import grpc
from google.protobuf.descriptor import FieldDescriptor

from democap.arrays import arrays_from_blocks, frames_to_arrays
from democap.v1 import (archive_pb2, archive_pb2_grpc, scene_pb2, session_pb2,
                        session_pb2_grpc, viewer_pb2, viewer_pb2_grpc)


class ExportError(Exception):
    """export_hdf5 received an incomplete or inconsistent file."""


def _request(cls, **fields):
    """cls(**fields), encoding str to UTF-8 where the field is `bytes` (request
    text fields are string in some versions of the protos, bytes in others)."""
    msg = cls()
    for name, value in fields.items():
        if value is None:
            continue
        fd = cls.DESCRIPTOR.fields_by_name[name]
        if fd.type == FieldDescriptor.TYPE_BYTES:
            enc = lambda v: v.encode("utf-8") if isinstance(v, str) else v
        elif fd.type == FieldDescriptor.TYPE_STRING:
            enc = lambda v: v.decode("utf-8") if isinstance(v, bytes) else str(v)
        else:
            enc = lambda v: v
        if fd.label == FieldDescriptor.LABEL_REPEATED:
            getattr(msg, name).extend(enc(v) for v in value)
        elif fd.type == FieldDescriptor.TYPE_MESSAGE:
            getattr(msg, name).CopyFrom(value)
        else:
            setattr(msg, name, enc(value))
    return msg


def _timestamp(t):
    """datetime (naive: UTC) or Unix seconds -> google.protobuf.Timestamp; None stays None."""
    if t is None:
        return None
    from google.protobuf.timestamp_pb2 import Timestamp
    ts = Timestamp()
    if hasattr(t, "timestamp"):
        if t.tzinfo is None:
            import datetime
            t = t.replace(tzinfo=datetime.timezone.utc)
        t = t.timestamp()
    ts.FromNanoseconds(int(round(float(t) * 1e9)))
    return ts


def _text(v):
    return v.decode("utf-8") if isinstance(v, bytes) else v


class Client:
    """One channel to a democap-server. Methods raise grpc.RpcError with the
    server's status (e.g. NOT_FOUND naming the session) on failure."""

    def __init__(self, addr, channel=None, token=None, tls_ca=None, tls_cert=None,
                 tls_key=None):
        """TLS when `tls_ca` (a PEM file) is given; `tls_cert`/`tls_key`
        present a client certificate; `token` ("NAME.SECRET", needs TLS) is
        sent as `authorization: Bearer` on every call (docs/security.md).
        Each defaults to $DEMOCAP_TOKEN, $DEMOCAP_TLS_CA, ... like `democap`."""
        self.addr = addr
        token = token or os.environ.get("DEMOCAP_TOKEN") or None
        tls_ca = tls_ca or os.environ.get("DEMOCAP_TLS_CA") or None
        tls_cert = tls_cert or os.environ.get("DEMOCAP_TLS_CERT") or None
        tls_key = tls_key or os.environ.get("DEMOCAP_TLS_KEY") or None
        options = [("grpc.max_receive_message_length", 64 << 20)]
        if channel is None and tls_ca is None:
            if token:
                raise ValueError("token needs TLS (tls_ca): a token sent in plaintext "
                                 "can be read off the wire")
            channel = grpc.insecure_channel(addr, options=options)
        elif channel is None:
            def read(path):
                with open(path, "rb") as f:
                    return f.read()
            creds = grpc.ssl_channel_credentials(
                root_certificates=read(tls_ca),
                private_key=read(tls_key) if tls_key else None,
                certificate_chain=read(tls_cert) if tls_cert else None)
            if token:
                creds = grpc.composite_channel_credentials(
                    creds, grpc.access_token_call_credentials(token))
            channel = grpc.secure_channel(addr, creds, options=options)
        self.channel = channel
        self._sessions = session_pb2_grpc.SessionServiceStub(self.channel)
        self._archive = archive_pb2_grpc.ArchiveServiceStub(self.channel)
        self._viewer = viewer_pb2_grpc.ViewerServiceStub(self.channel)
        self._parts = {}

    def close(self):
        self.channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def wait_ready(self, timeout_s=10):
        grpc.channel_ready_future(self.channel).result(timeout=timeout_s)
        return self

    def session(self, session_id):
        return self._sessions.GetSession(_request(session_pb2.GetSessionRequest, id=session_id))

    def sessions(self, status=None, assembly=None, operator=None, limit=None, complete=None,
                 min_mates=None, min_duration_s=None, max_duration_s=None, assembly_hash=None):
        """Stored and live sessions, newest first (all pages, at most `limit`).
        status: a SessionStatus value or its name ("ENDED", "SESSION_STATUS_LIVE");
        complete: only sessions whose every mate was ASSEMBLED; min_mates: at least
        that many mates assembled; durations are frames x 20 ms; assembly_hash: the
        content hash the session was captured with (Session.assembly_hash)."""
        if isinstance(status, str):
            name = status.upper()
            status = session_pb2.SessionStatus.Value(
                name if name.startswith("SESSION_STATUS_") else "SESSION_STATUS_" + name)
        out, token = [], ""
        while True:
            req = _request(session_pb2.ListSessionsRequest, status=status, assembly=assembly,
                           operator=operator, page_size=1000, page_token=token,
                           complete=complete, min_mates_assembled=min_mates,
                           min_duration_s=min_duration_s, max_duration_s=max_duration_s,
                           assembly_hash=assembly_hash)
            resp = self._sessions.ListSessions(req)
            out.extend(resp.sessions)
            token = _text(resp.next_page_token)
            if not token or (limit is not None and len(out) >= limit):
                return out[:limit] if limit is not None else out

    def part_names(self, assembly):
        """The assembly's instance names: the part axis of frames()' part_*."""
        assembly = _text(assembly)
        if assembly not in self._parts:
            a = self._sessions.GetAssembly(_request(session_pb2.GetAssemblyRequest, name=assembly))
            self._parts[assembly] = [_text(i.name) for i in a.instances]
        return self._parts[assembly]

    def raw_frames(self, session_id, from_tick=0, to_tick=0):
        """The stored democap.v1.Frame messages, in tick order."""
        return self._archive.GetFrames(_request(archive_pb2.GetFramesRequest,
                                                session_id=session_id, from_tick=from_tick,
                                                to_tick=to_tick))

    def frames(self, session_id, from_tick=0, to_tick=0):
        """The session's frames as NumPy arrays keyed as the HDF5 obs/ datasets,
        from GetFrameArrays (1024 frames a message, already in columns)."""
        req = _request(archive_pb2.GetFrameArraysRequest, session_id=session_id,
                       from_tick=from_tick, to_tick=to_tick)
        blocks, parts = [], None
        for b in self._archive.GetFrameArrays(req):
            blocks.append(b)
            parts = len(b.part_names)
        if parts is None:  # no frames: the shapes from the assembly
            parts = len(self.part_names(self.session(session_id).assembly))
        return arrays_from_blocks(blocks, parts)

    def frames_from_messages(self, session_id, from_tick=0, to_tick=0):
        """frames() computed in Python from the Frame messages of GetFrames:
        the same arrays, slower; a check of GetFrameArrays."""
        names = self.part_names(self.session(session_id).assembly)
        return frames_to_arrays(self.raw_frames(session_id, from_tick, to_tick), names)

    def events(self, session_id=None, kinds=None, assembly=None, after=None, before=None,
               limit=None):
        """With a session_id: that session's democap.v1.Event list (GetEvents).
        Without: events across every session (QueryEvents), oldest first, all
        pages up to `limit`, as QueryEventsResponse.Hit (session_id, time,
        event), filtered by assembly and a wall-time range (after/before:
        datetime or Unix seconds). kinds: EventKind values or names ("REFUSED")."""
        values = [scene_pb2.EventKind.Value(k.upper() if k.upper().startswith("EVENT_KIND_")
                                            else "EVENT_KIND_" + k.upper())
                  if isinstance(k, str) else k for k in (kinds or [])]
        if session_id is not None:
            if assembly is not None or after is not None or before is not None:
                raise ValueError("assembly/after/before: only across sessions (no session_id)")
            return list(self._archive.GetEvents(_request(archive_pb2.GetEventsRequest,
                                                         session_id=session_id,
                                                         kinds=values)).events)
        out, token = [], ""
        while True:
            page = 1000 if limit is None else max(1, min(1000, limit - len(out)))
            req = _request(archive_pb2.QueryEventsRequest, kinds=values, assembly=assembly,
                           after=_timestamp(after), before=_timestamp(before),
                           page_size=page, page_token=token)
            resp = self._archive.QueryEvents(req)
            out.extend(resp.events)
            token = _text(resp.next_page_token)
            if not token or (limit is not None and len(out) >= limit):
                return out[:limit] if limit is not None else out

    def subscribe(self, session_id, decimation=1, queue_size=0, timeout_s=None):
        """A generator of democap.v1.SceneUpdate of a live session; the last one
        of an ended session has session_status SESSION_STATUS_ENDED."""
        call = self._viewer.Subscribe(_request(viewer_pb2.SubscribeRequest,
                                               session_id=session_id, decimation=decimation,
                                               queue_size=queue_size), timeout=timeout_s)
        try:
            yield from call
        finally:
            call.cancel()

    def plan(self, session_id, **options):
        """The robot-independent assembly plan (ExtractPlanRequest options by name)."""
        return self._archive.ExtractPlan(_request(archive_pb2.ExtractPlanRequest,
                                                  session_id=session_id, **options))

    def export_hdf5(self, session_ids, path, valid_fraction=0.1, seed=0, compression=0):
        """Writes the sessions as one robomimic-layout HDF5 file at `path`
        (docs/hdf5.md), through `path`.part renamed when complete: a failure
        leaves nothing at `path`. Returns {"demos", "samples", "bytes"}."""
        if isinstance(session_ids, (str, bytes, int)):
            session_ids = [session_ids]
        req = _request(archive_pb2.ExportHdf5Request, session_ids=[str(_text(s)) for s in
                                                                   session_ids],
                       valid_fraction=valid_fraction, split_seed=seed,
                       compression_level=compression)
        tmp = os.fspath(path) + ".part"
        received, last = 0, None
        try:
            with open(tmp, "wb") as out:
                for chunk in self._archive.ExportHdf5(req):
                    if chunk.offset != received:
                        raise ExportError(f"bytes at offset {chunk.offset}, expected {received}")
                    out.write(chunk.data)
                    received += len(chunk.data)
                    last = chunk
            if last is None or received != last.total_bytes:
                raise ExportError(f"received {received} of "
                                  f"{last.total_bytes if last else '?'} bytes")
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.remove(tmp)
            raise
        return {"demos": last.demos, "samples": last.samples, "bytes": last.total_bytes}


def connect(addr="127.0.0.1:50551", timeout_s=10, **security):
    """A Client of the server at `addr`, once its channel is ready;
    `security`: Client's token, tls_ca, tls_cert, tls_key."""
    return Client(addr, **security).wait_ready(timeout_s)
