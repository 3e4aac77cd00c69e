"""drift_shm: a driftd chunk-queue client in pure Python (numpy + mmap only).

An external policy process (for example a PyTorch GR00T server on a GPU) becomes the writer of
a running driftd's chunk queue with this module: it takes the writer lease, reads the robot
state and the current step, and publishes action chunks aligned to absolute steps. The byte
layout and the protocol are in docs/queue.md; the C++ side is rt/chunk_queue.hpp.

    seg = Segment("/driftd-sim")            # driftd must be running with policy.source: external
    w = seg.writer()                          # takes the lease (one writer at a time)
    k = seg.current_step()
    q = seg.state()["position"]
    w.publish(rows, start_step=k + 1, obs_step=k)   # rows: (n, D) float32, physical units

The atomic operations the protocol needs (compare-and-swap on the lease token, fetch-add on
the seq and token counters, seq_cst stores of `latest`, release stores of a slot's generation)
come from the small C helper libdrift_shm_atomics.so (tools/shm_atomics, built by CMake and
installed next to driftd), loaded with ctypes: Python's mmap alone cannot do them. The helper
is found through $DRIFT_SHM_ATOMICS, the build tree next to this file, or the loader path.

The writer owns the lease only while it heartbeats: call heartbeat() at least every
lease_timeout / 4 while not publishing (publish() stamps it too). A writer whose heartbeat is
older than the timeout loses the lease to the next one that asks, and driftd refuses its chunks.
"""
import ctypes
import ctypes.util
import mmap
import os
import struct
import time

import numpy as np

MAGIC = 0x3154524654464944
LAYOUT_VERSION = 3
HEADER_BYTES = 448
NO_SLOT = 0xFFFFFFFF

# SegmentHeader offsets (docs/queue.md).
_GEOM = struct.Struct("<QIIIIIIQQQQQQQQdII I")
_EPOCH, _WRITER_PID, _WRITER_HB_NS, _WRITER_SEQ, _LEASES = 128, 192, 200, 208, 216
_LEASE_TOKEN, _LEASE_TIMEOUT = 224, 232
_SLOT_TOKEN = 72  # SlotHeader.lease_token
DEFAULT_LEASE_TIMEOUT_NS = 1_000_000_000
_LATEST, _HAZARD0, _HAZARD1 = 256, 320, 324
_MAILBOX_CMD, _MAILBOX_SEQ = 384, 392
# TelemetryBlock offsets (static_asserted in rt/shm_layout.hpp).
_T_ADOPTED, _T_PUBLISHED, _T_LIFECYCLE, _T_STEP, _T_LAST_DELAY = 40, 112, 120, 128, 152
# StateBlock offsets.
_S_SEQ, _S_TICK, _S_STEP, _S_STAMP, _S_JOINTS, _S_POS = 0, 8, 16, 24, 32, 40
MAX_JOINTS = 64


class LayoutError(RuntimeError):
    pass


class Segment:
    def __init__(self, name):
        path = "/dev/shm/" + name.lstrip("/")
        fd = os.open(path, os.O_RDWR)
        try:
            size = os.fstat(fd).st_size
            if size < HEADER_BYTES:
                raise LayoutError(f"{path}: {size} bytes is too small for a driftd segment")
            self.mm = mmap.mmap(fd, size, mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE)
        finally:
            os.close(fd)
        g = _GEOM.unpack_from(self.mm, 0)
        (magic, version, header_bytes, self.H, self.D, self.capacity, self.joints, _hash,
         total, self.state_off, self.tel_off, self.slots_off, self.stride, self.rows_off,
         self.mask_off, self.action_hz, self.ticks_per_step, self.owner_pid, ready) = g
        if magic != MAGIC:
            raise LayoutError(f"{path}: bad magic, not a driftd segment")
        if version != LAYOUT_VERSION or header_bytes != HEADER_BYTES:
            raise LayoutError(f"{path}: layout version {version} (header {header_bytes} bytes); "
                              f"this client speaks version {LAYOUT_VERSION}")
        if ready != 1:
            raise LayoutError(f"{path}: segment not initialised yet")
        if size < total:
            raise LayoutError(f"{path}: {size} bytes, the layout needs {total}")
        self.name = name

    # --- small typed accessors on the mapping ---
    def _u32(self, off):
        return struct.unpack_from("<I", self.mm, off)[0]

    def _u64(self, off):
        return struct.unpack_from("<Q", self.mm, off)[0]

    def _i64(self, off):
        return struct.unpack_from("<q", self.mm, off)[0]

    def _put_u32(self, off, v):
        struct.pack_into("<I", self.mm, off, v)

    def _put_u64(self, off, v):
        struct.pack_into("<Q", self.mm, off, v)

    def epoch(self):
        return self._u64(_EPOCH)

    def current_step(self):
        return self._i64(self.tel_off + _T_STEP)

    def adopted(self):
        return self._u64(self.tel_off + _T_ADOPTED)

    def published(self):
        return self._u64(self.tel_off + _T_PUBLISHED)

    def last_delay(self):
        return self._i64(self.tel_off + _T_LAST_DELAY)

    def state(self, attempts=100):
        """Latest robot state from the seqlock'd state block (None if every copy was torn)."""
        b = self.state_off
        for _ in range(attempts):
            s1 = self._u64(b + _S_SEQ)
            if s1 & 1 or s1 == 0:
                time.sleep(0.0001)
                continue
            n = min(self._u32(b + _S_JOINTS), MAX_JOINTS)
            pos = np.frombuffer(self.mm, np.float64, n, b + _S_POS).copy()
            vel = np.frombuffer(self.mm, np.float64, n, b + _S_POS + 8 * MAX_JOINTS).copy()
            step = self._i64(b + _S_STEP)
            if self._u64(b + _S_SEQ) == s1:
                return {"step": step, "position": pos, "velocity": vel}
        return None

    def writer(self):
        return Writer(self)

    def request(self, cmd):
        """Mailbox: 1 = e-stop, 2 = reset (driftd validates and acknowledges)."""
        self._put_u32(_MAILBOX_CMD, cmd)
        self._put_u64(_MAILBOX_SEQ, self._u64(_MAILBOX_SEQ) + 1)


def load_atomics():
    """The ctypes handle of libdrift_shm_atomics.so (see the module docstring)."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.environ.get("DRIFT_SHM_ATOMICS"),
                  os.path.join(here, "..", "build", "tools", "shm_atomics",
                               "libdrift_shm_atomics.so"),
                  ctypes.util.find_library("drift_shm_atomics"), "libdrift_shm_atomics.so"]
    errors = []
    for c in candidates:
        if not c:
            continue
        try:
            lib = ctypes.CDLL(c)
        except OSError as e:
            errors.append(f"{c}: {e}")
            continue
        u64, u32, vp = ctypes.c_uint64, ctypes.c_uint32, ctypes.c_void_p
        for name, res, args in (("drift_load_u64", u64, [vp]), ("drift_store_u64", None, [vp, u64]),
                                ("drift_load_u32", u32, [vp]), ("drift_store_u32", None, [vp, u32]),
                                ("drift_store_release_u64", None, [vp, u64]),
                                ("drift_cas_u64", ctypes.c_int, [vp, u64, u64]),
                                ("drift_fetch_add_u64", u64, [vp, u64]),
                                ("drift_fence_release", None, []), ("drift_fence_acquire", None, []),
                                ("drift_monotonic_ns", ctypes.c_int64, [])):
            f = getattr(lib, name)
            f.restype, f.argtypes = res, args
        return lib
    raise OSError("libdrift_shm_atomics.so not found (set DRIFT_SHM_ATOMICS): " + "; ".join(errors))


class Writer:
    """The queue's single writer: takes the lease (docs/queue.md, "Lease and token")."""

    def __init__(self, seg):
        self.seg = seg
        self.a = load_atomics()
        self.base = ctypes.addressof(ctypes.c_char.from_buffer(seg.mm))
        a, b = self.a, self.base
        timeout = struct.unpack_from("<q", seg.mm, _LEASE_TIMEOUT)[0] or DEFAULT_LEASE_TIMEOUT_NS
        held = a.drift_load_u64(b + _LEASE_TOKEN)
        for _ in range(8):
            now = a.drift_monotonic_ns()
            age = now - struct.unpack_from("<q", seg.mm, _WRITER_HB_NS)[0]
            if held != 0 and age < timeout:
                pid = a.drift_load_u32(b + _WRITER_PID)
                mine = " (this process already has a writer)" if pid == os.getpid() else ""
                raise RuntimeError(f"{seg.name}: writer lease is held by pid {pid} (token {held}, "
                                   f"heartbeat {age / 1e6:.0f} ms ago){mine}")
            token = a.drift_fetch_add_u64(b + _LEASES, 1) + 1
            a.drift_store_u64(b + _WRITER_HB_NS, now)
            if a.drift_cas_u64(b + _LEASE_TOKEN, held, token):
                a.drift_store_u32(b + _WRITER_PID, os.getpid())
                self.token = token
                self.next_slot = 0
                return
            held = a.drift_load_u64(b + _LEASE_TOKEN)
        raise RuntimeError(f"{seg.name}: writer lease is contended")

    def holds_lease(self):
        return self.token != 0 and self.a.drift_load_u64(self.base + _LEASE_TOKEN) == self.token

    def close(self):
        if self.token != 0:
            self.a.drift_cas_u64(self.base + _LEASE_TOKEN, self.token, 0)
            self.token = 0

    def heartbeat(self):
        """Stamps the heartbeat; False once the lease has passed to another writer."""
        if not self.holds_lease():
            return False
        self.a.drift_store_u64(self.base + _WRITER_HB_NS, self.a.drift_monotonic_ns())
        return True

    def _free_slot(self):
        s, a, b = self.seg, self.a, self.base
        latest = a.drift_load_u64(b + _LATEST)  # seq_cst, after our previous `latest` store
        busy = {a.drift_load_u32(b + _HAZARD0), a.drift_load_u32(b + _HAZARD1)}
        if latest != 0:
            busy.add(latest & 0xFF)
        for n in range(s.capacity):
            slot = (self.next_slot + n) % s.capacity
            if slot not in busy:
                self.next_slot = (slot + 1) % s.capacity
                return slot
        raise RuntimeError("no free slot (capacity < 4?)")

    def publish(self, rows, start_step, obs_step, prefix_len=0, exec_offset=0, mask=None,
                epoch=None):
        """Validates and publishes one chunk; raises ValueError naming the problem."""
        s = self.seg
        rows = np.ascontiguousarray(rows, dtype=np.float32)
        if rows.ndim != 2 or rows.shape[1] != s.D:
            raise ValueError(f"rows must be (n, {s.D}), got {rows.shape}")
        n = rows.shape[0]
        if not 1 <= n <= s.H:
            raise ValueError(f"rows: {n} rows, the queue takes 1..{s.H}")
        if not np.isfinite(rows).all():
            raise ValueError("rows contain NaN or Inf")
        if not (0 <= prefix_len <= n and 0 <= exec_offset <= prefix_len):
            raise ValueError("need 0 <= exec_offset <= prefix_len <= rows")
        epoch = s.epoch() if epoch is None else epoch
        if epoch != s.epoch():
            raise ValueError(f"epoch {epoch} is stale (driftd is at {s.epoch()})")
        if start_step + n <= s.current_step():
            raise ValueError("the chunk ends before the current step")
        m = np.ones(s.D, np.uint8) if mask is None else np.asarray(mask, np.uint8)
        if m.shape != (s.D,) or m.max() > 1:
            raise ValueError("mask must be D bytes of 0/1")
        if not self.heartbeat():
            raise RuntimeError("the writer lease was lost (another writer took it)")
        a, b = self.a, self.base
        slot = self._free_slot()
        base = s.slots_off + slot * s.stride
        gen = a.drift_load_u64(b + base)
        odd = gen + 1 if gen % 2 == 0 else gen + 2
        a.drift_store_u64(b + base, odd)  # the slot is being written
        a.drift_fence_release()
        seq = a.drift_fetch_add_u64(b + _WRITER_SEQ, 1) + 1
        struct.pack_into("<QQqqIIIIqIIQ", s.mm, base + 8, seq, epoch, start_step, obs_step, n,
                         s.D, prefix_len, exec_offset, time.monotonic_ns(), 9, 0, self.token)
        s.mm[base + s.rows_off: base + s.rows_off + rows.nbytes] = rows.tobytes()
        s.mm[base + s.mask_off: base + s.mask_off + s.D] = m.tobytes()
        a.drift_store_release_u64(b + base, odd + 1)  # complete
        a.drift_store_u64(b + _LATEST, (seq << 8) | slot)
        return seq
