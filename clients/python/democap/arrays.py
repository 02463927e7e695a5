"""Frames as NumPy arrays: the fields, shapes and conventions of the HDF5
export's data/demo_N/obs/ (docs/hdf5.md), computed the same way as
server/export/hdf5_dataset.cc so the two compare equal."""
import numpy as np

from democap.v1 import hand_pb2

SIDES = (("left", hand_pb2.HAND_SIDE_LEFT), ("right", hand_pb2.HAND_SIDE_RIGHT))
CONTACT_SLOTS = 6  # Finger enum: thumb, index, middle, ring, pinky, palm

OBS_KEYS = tuple(
    f"{side}_{k}" for side, _ in SIDES
    for k in ("present", "palm_pos", "palm_quat", "joint_pos", "contacts")
) + ("part_pos", "part_quat", "grasped_by", "time_s", "tick")


def frames_to_arrays(frames, part_names):
    """A list of democap.v1.Frame -> dict of arrays keyed by OBS_KEYS.

    Absent hands and parts are NaN (contacts 0, *_present 0); parts follow
    `part_names` (the assembly's instances), as the export's obs/part_*."""
    frames = list(frames)
    T, P = len(frames), len(part_names)
    out = {}
    index = {name: i for i, name in enumerate(part_names)}
    for side, _ in SIDES:
        out[f"{side}_present"] = np.zeros(T, np.uint8)
        out[f"{side}_palm_pos"] = np.full((T, 3), np.nan)
        out[f"{side}_palm_quat"] = np.full((T, 4), np.nan)
        out[f"{side}_joint_pos"] = np.full((T, 5, 5, 3), np.nan)
        out[f"{side}_contacts"] = np.zeros((T, CONTACT_SLOTS), np.uint8)
    part_pos = np.full((T, P, 3), np.nan)
    part_quat = np.full((T, P, 4), np.nan)
    grasped_by = np.zeros((T, P), np.uint8)
    time_us = np.empty(T, np.int64)
    tick = np.empty(T, np.int64)
    views = {side: (out[f"{side}_present"], out[f"{side}_palm_pos"], out[f"{side}_palm_quat"],
                    out[f"{side}_joint_pos"], out[f"{side}_contacts"]) for side, _ in SIDES}
    side_name = {value: side for side, value in SIDES}
    for t, f in enumerate(frames):
        tick[t] = f.tick
        time_us[t] = f.time_us
        for hs in f.hands:
            h = hs.hand
            side = side_name.get(h.side)
            if side is None:
                continue
            present, pos, quat, joints, contacts = views[side]
            present[t] = 1
            p, q = h.palm_position_m, h.palm_orientation
            pos[t] = (p.x, p.y, p.z)
            quat[t] = (q.w, q.x, q.y, q.z)
            jt = joints[t]
            for d, digit in enumerate(h.digits[:5]):
                bones = digit.bones
                if bones:
                    v = bones[0].prev_joint_m
                    jt[d, 0] = (v.x, v.y, v.z)
                for b, bone in enumerate(bones[:4]):
                    v = bone.next_joint_m
                    jt[d, b + 1] = (v.x, v.y, v.z)
            for fc in hs.contacts:
                if 0 <= fc.finger < CONTACT_SLOTS and len(fc.parts) > 0:
                    contacts[t, fc.finger] = 1
        for part in f.parts:
            i = index.get(part.instance)
            if i is None:
                continue
            p, q = part.pose.position_m, part.pose.orientation
            part_pos[t, i] = (p.x, p.y, p.z)
            part_quat[t, i] = (q.w, q.x, q.y, q.z)
            grasped_by[t, i] = part.grasped_by
    out.update(part_pos=part_pos, part_quat=part_quat, grasped_by=grasped_by,
               time_s=time_us / 1e6, tick=tick)
    return out


def _layout(parts):
    """obs key -> (dtype, inner shape), as docs/hdf5.md."""
    out = {}
    for side, _ in SIDES:
        out.update({f"{side}_present": (np.uint8, ()), f"{side}_palm_pos": (np.float64, (3,)),
                    f"{side}_palm_quat": (np.float64, (4,)),
                    f"{side}_joint_pos": (np.float64, (5, 5, 3)),
                    f"{side}_contacts": (np.uint8, (CONTACT_SLOTS,))})
    out.update(part_pos=(np.float64, (parts, 3)), part_quat=(np.float64, (parts, 4)),
               grasped_by=(np.uint8, (parts,)), time_s=(np.float64, ()), tick=(np.int64, ()))
    return out


def arrays_from_blocks(blocks, parts):
    """GetFrameArrays' FrameArrays messages -> dict of arrays keyed by OBS_KEYS
    (the columns are raw little-endian values, row-major)."""
    out = {}
    for key, (dtype, inner) in _layout(parts).items():
        dt = np.dtype(dtype).newbyteorder("<")
        pieces = [np.frombuffer(b.columns[key], dt).reshape((b.rows,) + inner)
                  for b in blocks if key in b.columns]
        out[key] = (np.concatenate(pieces) if pieces else np.empty((0,) + inner, dt)).astype(
            dtype, copy=False)
    return out
