"""drift_vision: a client of driftd's observation and feature boards in pure Python (numpy + mmap).

A backbone process (for example the GR00T vision-language model on a GPU) runs next to driftd:
it reads the latest camera frames, the robot state they were paired with and the task
instruction from the **observation board**, runs the backbone, and writes the vision-language
tokens to the **feature board**, stamped with the observations they were computed from. The
inference worker in driftd runs the drifting head on them (its cross-attention K/V cache is
keyed by the feature sequence number). Byte layout and protocol: docs/vision_boards.md; the C++
side is vision/boards/.

Running a real backbone next to the daemon (driftd creates both boards, drift-vision writes the
camera frames; the names come from the config, e.g. /driftd-sim-obs and /driftd-sim-feat; give the backbone's user the board's group
with the config's group setting, or run it as the same user)::

    import time, numpy as np, torch
    import drift_vision as dv                      # PYTHONPATH=tools

    obs = dv.ObservationBoard.open("/driftd-sim-obs")      # read-only mapping
    feat = dv.FeatureBoard.open("/driftd-sim-feat")        # the one writer of the features
    assert feat.dim == MODEL_DIM and feat.max_tokens >= MODEL_MAX_TOKENS
    mean, std = (0.485, 0.456, 0.406), (0.229, 0.224, 0.225)  # your model's preprocessing
    last = None
    while obs.owner_alive():                           # ends when driftd goes away
        frames = [obs.read_latest(c) for c in range(len(obs.cameras))]
        if any(f is None for f in frames):             # a camera has not delivered yet
            time.sleep(0.005); continue
        seqs = tuple(meta["frame_seq"] for meta, _ in frames)
        if seqs == last:                               # nothing new: don't recompute
            time.sleep(0.002); continue
        last = seqs
        images = np.stack([dv.normalize(img, mean, std) for _, img in frames])  # [N,3,H,W]
        text = obs.read_instruction() or ""
        with torch.inference_mode():                   # e.g. the GR00T VLM on cuda:0
            tokens, is_image, valid = run_backbone(torch.from_numpy(images).cuda(), text)
        feat.write(tokens.float().cpu().numpy(),       # [S, D_vl] float32
                   is_image.cpu().numpy(), valid.cpu().numpy(),   # [S] 0/1 each
                   [meta for meta, _ in frames])       # stamps: frame_seq, capture, step, state

`run_backbone` is your model's forward pass: its last hidden states [S, D_vl] (S <= the board's
max_tokens), a 0/1 image-token mask and a 0/1 validity (attention) mask. `write` fills the
feature metadata from the observation metadata: the frame_seq of each camera, and the capture
time, action step and robot-state stamp of the oldest frame (driftd measures the delay from it).

Memory ordering: Python cannot issue the C++ release/acquire operations. On x86-64 (total store
order) aligned 8-byte loads and stores are atomic and stay in program order, which is what the
seqlock needs; every read is re-checked against the buffer's generation, and the C++ reader
validates every write it adopts (sizes, masks, finiteness), so a broken client is refused, not
executed. Start one feature writer at a time.

CLI::

    python3 tools/drift_vision.py info NAME              # either board: geometry, sequence numbers
    python3 tools/drift_vision.py grab NAME CAMERA OUT.npy   # latest frame of a camera (HxWx3 u8)
"""
import mmap
import os
import struct
import sys
import time

import numpy as np

OBS_MAGIC = 0x3153424F54465244  # "DRFTOBS1" little-endian
FEAT_MAGIC = 0x3141454654465244  # "DRFTFEA1"
QUEUE_MAGIC = 0x3154524654464944  # driftd chunk-queue segment (docs/queue.md)
LAYOUT_VERSION = 1
OBS_HEADER_BYTES = 512
FEAT_HEADER_BYTES = 192
MAX_CAMERAS = 8
NAME_BYTES = 32
INSTRUCTION_CAPACITY = 256
CHANNELS = 3
MAX_JOINTS = 64
OBS_INSTRUCTION_BYTES = 320
OBS_CAMERA_CONTROL_BYTES = 64
OBS_BUFFER_HEADER_BYTES = 576
FEAT_BUFFER_HEADER_BYTES = 128
FEAT_MAX_CAMERAS = 8
READ_ATTEMPTS = 64

_PREFIX = struct.Struct("<QIIIIqQQ")  # magic version header_bytes owner_pid ready created hash total
_OBS_GEOM = struct.Struct("<8I7Q")  # at 64
_OBS_META = struct.Struct("<QqqqIIII")  # at buffer + 8
_FEAT_GEOM = struct.Struct("<4I5Q")  # at 64
_FEAT_META = struct.Struct("<QII8QqqqqII")  # at buffer + 8


class LayoutError(RuntimeError):
    """The segment is not the board this client speaks (magic, version, sizes)."""


class BoardBusy(RuntimeError):
    """Every bounded read attempt raced with the writer; try again."""


class BoardCorrupt(RuntimeError):
    """Counts or sizes in the board are inconsistent with its header (a broken writer)."""


def _align(v, a):
    return (v + a - 1) // a * a


def _fnv(values):
    h = 0xCBF29CE484222325
    for v in values:
        for i in range(8):
            h ^= (v >> (8 * i)) & 0xFF
            h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def obs_layout(cameras, width, height, joints):
    """Offsets of an observation board (must equal computeObsLayout in C++)."""
    pixel_bytes = width * height * CHANNELS
    instruction_offset = OBS_HEADER_BYTES
    cameras_offset = _align(instruction_offset + OBS_INSTRUCTION_BYTES, 4096)
    buffer_offset = OBS_CAMERA_CONTROL_BYTES
    pixels_offset = OBS_BUFFER_HEADER_BYTES
    buffer_stride = _align(pixels_offset + pixel_bytes, 64)
    camera_stride = _align(buffer_offset + 2 * buffer_stride, 4096)
    total = cameras_offset + cameras * camera_stride
    h = _fnv([LAYOUT_VERSION, cameras, width, height, CHANNELS, joints, INSTRUCTION_CAPACITY,
              MAX_JOINTS, OBS_HEADER_BYTES, OBS_BUFFER_HEADER_BYTES, OBS_INSTRUCTION_BYTES,
              pixel_bytes, instruction_offset, cameras_offset, camera_stride, buffer_offset,
              buffer_stride, pixels_offset, total])
    return dict(pixel_bytes=pixel_bytes, instruction_offset=instruction_offset,
                cameras_offset=cameras_offset, camera_stride=camera_stride,
                buffer_offset=buffer_offset, buffer_stride=buffer_stride,
                pixels_offset=pixels_offset, total_bytes=total, hash=h)


def feat_layout(max_tokens, dim):
    """Offsets of a feature board (must equal computeFeatLayout in C++)."""
    buffers_offset = _align(FEAT_HEADER_BYTES, 4096)
    tokens_offset = FEAT_BUFFER_HEADER_BYTES
    is_image_offset = tokens_offset + _align(max_tokens * dim * 4, 8)
    valid_offset = is_image_offset + _align(max_tokens, 8)
    buffer_stride = _align(valid_offset + max_tokens, 64)
    total = _align(buffers_offset + 2 * buffer_stride, 4096)
    h = _fnv([LAYOUT_VERSION, max_tokens, dim, FEAT_MAX_CAMERAS, FEAT_HEADER_BYTES,
              FEAT_BUFFER_HEADER_BYTES, buffers_offset, buffer_stride, tokens_offset,
              is_image_offset, valid_offset, total])
    return dict(buffers_offset=buffers_offset, buffer_stride=buffer_stride,
                tokens_offset=tokens_offset, is_image_offset=is_image_offset,
                valid_offset=valid_offset, total_bytes=total, hash=h)


def normalize(rgb, mean, std):
    """HxWx3 uint8 RGB -> 3xHxW float32 (rgb / 255 - mean) / std.

    Computed as C++ vision::normalizeChw does, so the two agree bit for bit: in float32,
    v * scale + bias with scale = 1 / (255 * std) and bias = -mean / std."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"normalize expects HxWx3 uint8, got {rgb.dtype} {rgb.shape}")
    m = np.asarray(mean, np.float32).reshape(3)
    s = np.asarray(std, np.float32).reshape(3)
    scale = (np.float32(1.0) / (np.float32(255.0) * s)).astype(np.float32)
    bias = (-m / s).astype(np.float32)
    x = rgb.transpose(2, 0, 1).astype(np.float32)
    return np.ascontiguousarray(x * scale[:, None, None] + bias[:, None, None], dtype=np.float32)


class _Board:
    """A mapping of /dev/shm/NAME with its checked 64-byte prefix."""

    KIND = "board"

    def __init__(self, name, writable, magic, header_bytes):
        path = "/dev/shm/" + name.lstrip("/")
        where = f"{self.KIND} {name!r}: "
        fd = os.open(path, os.O_RDWR if writable else os.O_RDONLY)
        try:
            size = os.fstat(fd).st_size
            if size < header_bytes:
                raise LayoutError(f"{where}segment is {size} bytes, smaller than the header "
                                  f"({header_bytes} bytes; truncated or not a board)")
            prot = mmap.PROT_READ | (mmap.PROT_WRITE if writable else 0)
            self.mm = mmap.mmap(fd, size, mmap.MAP_SHARED, prot)
        finally:
            os.close(fd)
        (m, version, hbytes, self.owner_pid, ready, self.created_ns, self.layout_hash,
         self.total_bytes) = _PREFIX.unpack_from(self.mm, 0)
        if m != magic:
            kind = {OBS_MAGIC: "an observation board", FEAT_MAGIC: "a feature board",
                    QUEUE_MAGIC: "a driftd chunk-queue segment"}.get(m)
            raise LayoutError(where + (f"is {kind}" if kind else "bad magic (not a drift board)"))
        if version != LAYOUT_VERSION:
            raise LayoutError(f"{where}layout version {version}, this client speaks version "
                              f"{LAYOUT_VERSION}")
        if hbytes != header_bytes:
            raise LayoutError(f"{where}header is {hbytes} bytes, this client's is {header_bytes}")
        if ready != 1:
            raise LayoutError(f"{where}not initialised yet (ready != 1)")
        if self.total_bytes > size:
            raise LayoutError(f"{where}segment is {size} bytes, its header says "
                              f"{self.total_bytes} (truncated)")
        self.name = name
        self.size = size
        self._where = where

    def _check_layout(self, want, have):
        if want["hash"] != self.layout_hash or want["total_bytes"] != self.total_bytes or any(
                want[k] != v for k, v in have.items()):
            raise LayoutError(f"{self._where}layout hash/sizes/offsets differ from this "
                              f"client's layout (header {self.total_bytes} bytes, expected "
                              f"{want['total_bytes']})")

    def _u64(self, off):
        return struct.unpack_from("<Q", self.mm, off)[0]

    def _put_u64(self, off, v):
        # One aligned 8-byte store (numpy element assignment), never split.
        np.frombuffer(self.mm, np.uint64, 1, off)[0] = v

    def owner_alive(self):
        """Whether the process that created the board (driftd) still runs."""
        try:
            os.kill(self.owner_pid, 0)
            return True
        except ProcessLookupError:
            return False
        except PermissionError:
            return True

    def close(self):
        self.mm.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class ObservationBoard(_Board):
    """The daemon's latest frames (read-only mapping). `cameras` lists the camera names."""

    KIND = "observation board"

    def __init__(self, name):
        super().__init__(name, False, OBS_MAGIC, OBS_HEADER_BYTES)
        g = _OBS_GEOM.unpack_from(self.mm, 64)
        (n, self.width, self.height, channels, self.joints, icap, max_joints, _r,
         pixel_bytes, ioff, coff, cstride, boff, bstride, poff) = g
        w = self._where
        if not 1 <= n <= MAX_CAMERAS:
            raise LayoutError(f"{w}camera count {n} out of range")
        if channels != CHANNELS or icap != INSTRUCTION_CAPACITY or max_joints != MAX_JOINTS:
            raise LayoutError(f"{w}channels/instruction capacity/max joints differ")
        if not (1 <= self.width <= 4096 and 1 <= self.height <= 4096 and self.joints <= 64):
            raise LayoutError(f"{w}geometry {self.width}x{self.height} joints={self.joints} "
                              "out of range")
        lay = obs_layout(n, self.width, self.height, self.joints)
        self._check_layout(lay, dict(pixel_bytes=pixel_bytes, instruction_offset=ioff,
                                     cameras_offset=coff, camera_stride=cstride,
                                     buffer_offset=boff, buffer_stride=bstride,
                                     pixels_offset=poff))
        self.lay = lay
        self.cameras = []
        for i in range(n):
            raw = bytes(self.mm[256 + 32 * i:256 + 32 * (i + 1)])
            if b"\0" not in raw:
                raise LayoutError(f"{w}camera name {i} is not NUL-terminated")
            self.cameras.append(raw.split(b"\0", 1)[0].decode())

    @classmethod
    def open(cls, name):
        return cls(name)

    def _cam(self, cam):
        if isinstance(cam, str):
            if cam not in self.cameras:
                raise KeyError(f"{self._where}no camera {cam!r} (has {self.cameras})")
            return self.cameras.index(cam)
        if not 0 <= cam < len(self.cameras):
            raise IndexError(f"{self._where}camera index {cam} out of range")
        return cam

    def latest_frame_seq(self, cam):
        lay = self.lay
        return self._u64(lay["cameras_offset"] + self._cam(cam) * lay["camera_stride"]) >> 1

    def read_latest(self, cam, pixels=True):
        """(meta dict, HxWx3 uint8 copy) of a camera's latest frame, None if it has none yet.
        `cam` is an index or a name. Raises BoardBusy / BoardCorrupt."""
        c = self._cam(cam)
        lay = self.lay
        ctl = lay["cameras_offset"] + c * lay["camera_stride"]
        for _ in range(READ_ATTEMPTS):
            latest = self._u64(ctl)
            if latest == 0:
                return None
            buf = ctl + lay["buffer_offset"] + (latest & 1) * lay["buffer_stride"]
            g1 = self._u64(buf)
            if g1 & 1:
                time.sleep(0)
                continue
            (frame_seq, capture_ns, step, state_ns, joints, width, height,
             channels) = _OBS_META.unpack_from(self.mm, buf + 8)
            q = np.frombuffer(self.mm, np.float64, MAX_JOINTS, buf + 64).copy()
            img = None
            if pixels:
                img = np.frombuffer(self.mm, np.uint8, lay["pixel_bytes"],
                                    buf + lay["pixels_offset"]).copy()
            if self._u64(buf) != g1:
                continue
            if (joints > self.joints or width != self.width or height != self.height
                    or channels != CHANNELS or frame_seq == 0 or frame_seq < latest >> 1):
                raise BoardCorrupt(f"{self._where}camera {self.cameras[c]}: frame {frame_seq} "
                                   f"has joints={joints} {width}x{height}x{channels}")
            meta = dict(camera=self.cameras[c], frame_seq=frame_seq, capture_ns=capture_ns,
                        step=step, state_ns=state_ns, joints=joints, q=q[:joints],
                        width=width, height=height)
            return meta, (img.reshape(self.height, self.width, CHANNELS) if pixels else None)
        raise BoardBusy(f"{self._where}camera {self.cameras[c]}: every read raced the writer")

    def read_instruction(self, with_seq=False):
        """The task instruction (str), None if none was written; (text, seq) with with_seq."""
        off = self.lay["instruction_offset"]
        for _ in range(READ_ATTEMPTS):
            g1 = self._u64(off)
            if g1 & 1:
                time.sleep(0)
                continue
            if g1 == 0:
                return (None, 0) if with_seq else None
            seq, length = struct.unpack_from("<QI", self.mm, off + 8)
            raw = bytes(self.mm[off + 64:off + 64 + min(length, INSTRUCTION_CAPACITY)])
            if self._u64(off) != g1:
                continue
            if length > INSTRUCTION_CAPACITY:
                raise BoardCorrupt(f"{self._where}instruction length {length}")
            text = raw.decode("utf-8", errors="replace")
            return (text, seq) if with_seq else text
        raise BoardBusy(f"{self._where}instruction: every read raced the writer")

    def heartbeat_ns(self):
        return struct.unpack_from("<q", self.mm, 192)[0]


class FeatureBoard(_Board):
    """The feature board, mapped writable: this process becomes the backbone that writes it."""

    KIND = "feature board"

    def __init__(self, name, writable=True):
        super().__init__(name, writable, FEAT_MAGIC, FEAT_HEADER_BYTES)
        (self.max_tokens, self.dim, max_cameras, _r, boff, bstride, toff, ioff,
         voff) = _FEAT_GEOM.unpack_from(self.mm, 64)
        w = self._where
        if not (1 <= self.max_tokens <= 8192 and 1 <= self.dim <= 16384):
            raise LayoutError(f"{w}max_tokens={self.max_tokens} dim={self.dim} out of range")
        if max_cameras != FEAT_MAX_CAMERAS:
            raise LayoutError(f"{w}max_cameras {max_cameras}, this client has {FEAT_MAX_CAMERAS}")
        lay = feat_layout(self.max_tokens, self.dim)
        self._check_layout(lay, dict(buffers_offset=boff, buffer_stride=bstride,
                                     tokens_offset=toff, is_image_offset=ioff,
                                     valid_offset=voff))
        self.lay = lay
        self._seq = 0

    @classmethod
    def open(cls, name, writable=True):
        return cls(name, writable)

    def latest_seq(self):
        return self._u64(128) >> 1

    def write(self, tokens, is_image, valid, obs_metas, feature_seq=None):
        """Publishes tokens [S, D] float32 with 0/1 masks [S], stamped from `obs_metas` (the
        meta dicts of read_latest, one per camera used). Returns the feature_seq written."""
        tokens = np.ascontiguousarray(tokens, dtype=np.float32)
        is_image = np.ascontiguousarray(is_image, dtype=np.uint8)
        valid = np.ascontiguousarray(valid, dtype=np.uint8)
        w = self._where
        if tokens.ndim != 2 or tokens.shape[1] != self.dim:
            raise ValueError(f"{w}tokens must be [S, {self.dim}], got {tokens.shape}")
        s = tokens.shape[0]
        if not 1 <= s <= self.max_tokens:
            raise ValueError(f"{w}{s} tokens, the board holds 1..{self.max_tokens}")
        if is_image.shape != (s,) or valid.shape != (s,):
            raise ValueError(f"{w}masks must be [{s}], got {is_image.shape} / {valid.shape}")
        if (is_image > 1).any() or (valid > 1).any() or not valid.any():
            raise ValueError(f"{w}masks must be 0/1 with at least one valid token")
        if not np.isfinite(tokens).all():
            raise ValueError(f"{w}tokens contain NaN/Inf")
        if len(obs_metas) > FEAT_MAX_CAMERAS:
            raise ValueError(f"{w}at most {FEAT_MAX_CAMERAS} observations")
        frames = [m["frame_seq"] for m in obs_metas] + [0] * (FEAT_MAX_CAMERAS - len(obs_metas))
        oldest = min(obs_metas, key=lambda m: m["capture_ns"]) if obs_metas else None
        cap, step, state = ((oldest["capture_ns"], oldest["step"], oldest["state_ns"])
                            if oldest else (0, 0, 0))
        latest = self._u64(128)
        seq = max(self._seq, latest >> 1) + 1 if feature_seq is None else feature_seq
        if seq <= latest >> 1:
            raise ValueError(f"{w}feature_seq {seq} is not after the board's {latest >> 1}")
        lay = self.lay
        b = 0 if latest == 0 else (latest & 1) ^ 1
        buf = lay["buffers_offset"] + b * lay["buffer_stride"]
        g = self._u64(buf)
        odd = g + 2 if g & 1 else g + 1
        self._put_u64(buf, odd)
        _FEAT_META.pack_into(self.mm, buf + 8, seq, len(obs_metas), s, *frames, cap, step, state,
                             time.monotonic_ns(), self.dim, os.getpid())
        np.frombuffer(self.mm, np.float32, s * self.dim, buf + lay["tokens_offset"])[:] = \
            tokens.ravel()
        np.frombuffer(self.mm, np.uint8, s, buf + lay["is_image_offset"])[:] = is_image
        np.frombuffer(self.mm, np.uint8, s, buf + lay["valid_offset"])[:] = valid
        self._put_u64(buf, odd + 1)
        self._put_u64(128, seq << 1 | b)
        self._seq = seq
        return seq

    def read(self):
        """(meta dict, tokens [S, D], is_image [S], valid [S]) of the latest write, or None."""
        lay = self.lay
        for _ in range(READ_ATTEMPTS):
            latest = self._u64(128)
            if latest == 0:
                return None
            buf = lay["buffers_offset"] + (latest & 1) * lay["buffer_stride"]
            g1 = self._u64(buf)
            if g1 & 1:
                continue
            v = _FEAT_META.unpack_from(self.mm, buf + 8)
            seq, n_cams, s = v[0], v[1], v[2]
            sc = min(s, self.max_tokens)
            tok = np.frombuffer(self.mm, np.float32, sc * self.dim,
                                buf + lay["tokens_offset"]).copy()
            img = np.frombuffer(self.mm, np.uint8, sc, buf + lay["is_image_offset"]).copy()
            val = np.frombuffer(self.mm, np.uint8, sc, buf + lay["valid_offset"]).copy()
            if self._u64(buf) != g1:
                continue
            if s != sc or s == 0 or v[15] != self.dim or n_cams > FEAT_MAX_CAMERAS:
                raise BoardCorrupt(f"{self._where}tokens={s} dim={v[15]} n_cameras={n_cams}")
            meta = dict(feature_seq=seq, n_cameras=n_cams, obs_frame_seq=list(v[3:3 + n_cams]),
                        obs_capture_ns=v[11], obs_step=v[12], obs_state_ns=v[13],
                        written_ns=v[14], tokens=s, dim=v[15], writer_pid=v[16])
            return meta, tok.reshape(s, self.dim), img, val
        raise BoardBusy(f"{self._where}every read raced the writer")


def _info(name):
    path = "/dev/shm/" + name.lstrip("/")
    with open(path, "rb") as f:
        magic = struct.unpack("<Q", f.read(8))[0]
    if magic == OBS_MAGIC:
        with ObservationBoard.open(name) as b:
            print(f"observation board {name}: {b.width}x{b.height} RGB, joints={b.joints}, "
                  f"owner pid {b.owner_pid}, heartbeat {b.heartbeat_ns()} ns")
            for i, c in enumerate(b.cameras):
                print(f"  camera {i} {c!r}: frame_seq {b.latest_frame_seq(i)}")
            print(f"  instruction: {b.read_instruction()!r}")
    elif magic == FEAT_MAGIC:
        with FeatureBoard.open(name, writable=False) as b:
            print(f"feature board {name}: max_tokens={b.max_tokens} dim={b.dim}, "
                  f"owner pid {b.owner_pid}, feature_seq {b.latest_seq()}")
            r = b.read()
            if r is not None:
                print("  latest:", {k: v for k, v in r[0].items()})
    else:
        raise LayoutError(f"{name}: bad magic (not a drift board)")


def main(argv):
    if len(argv) >= 2 and argv[0] == "info":
        _info(argv[1])
        return 0
    if len(argv) == 4 and argv[0] == "grab":
        with ObservationBoard.open(argv[1]) as b:
            cam = int(argv[2]) if argv[2].isdigit() else argv[2]
            r = b.read_latest(cam)
            if r is None:
                print("no frame yet", file=sys.stderr)
                return 1
            np.save(argv[3], r[1])
            print({k: v for k, v in r[0].items() if k != "q"})
        return 0
    print(__doc__.split("CLI::", 1)[1], file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
