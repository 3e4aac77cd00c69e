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

Python cannot issue the CPU fences the C++ writer uses. On x86-64 (total store order) plain
aligned 4/8-byte stores are atomic and stay in program order, which is what the protocol needs
on the writer side; the one reordering x86 allows (a later load passing an earlier store) only
matters between publishing `latest` and reading the hazards for the *next* publish, which this
client separates by the Python interpreter's own latency (microseconds). The lease is taken
with a read-check-write-verify sequence, not a compare-and-swap: start only one writer. Use the
C++ ChunkWriter where these caveats matter.
"""
import mmap
import os
import struct
import time

import numpy as np

MAGIC = 0x3154524654464944
LAYOUT_VERSION = 1
HEADER_BYTES = 448
NO_SLOT = 0xFFFFFFFF

# SegmentHeader offsets (docs/queue.md).
_GEOM = struct.Struct("<QIIIIIIQQQQQQQQdII I")
_EPOCH, _WRITER_PID, _WRITER_HB, _WRITER_SEQ, _LEASES = 128, 192, 200, 208, 216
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


def _alive(pid):
    try:
        os.kill(pid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True


class Writer:
    """The queue's single writer (see the module docstring for the lease caveat)."""

    def __init__(self, seg):
        self.seg = seg
        me = os.getpid()
        holder = seg._u32(_WRITER_PID)
        if holder != 0 and _alive(holder):
            mine = " (this process already has a writer)" if holder == me else ""
            raise RuntimeError(f"{seg.name}: writer lease is held by pid {holder}{mine}")
        seg._put_u32(_WRITER_PID, me)
        time.sleep(0.001)
        if seg._u32(_WRITER_PID) != me:
            raise RuntimeError(f"{seg.name}: lost the writer lease to pid {seg._u32(_WRITER_PID)}")
        seg._put_u64(_LEASES, seg._u64(_LEASES) + 1)
        self.pid = me
        self.next_slot = 0

    def close(self):
        if self.seg._u32(_WRITER_PID) == self.pid:
            self.seg._put_u32(_WRITER_PID, 0)

    def heartbeat(self):
        self.seg._put_u64(_WRITER_HB, self.seg._u64(_WRITER_HB) + 1)

    def _free_slot(self):
        s = self.seg
        latest = s._u64(_LATEST)
        busy = {s._u32(_HAZARD0), s._u32(_HAZARD1)}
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
        if s._u32(_WRITER_PID) != self.pid:
            raise RuntimeError("the writer lease was lost")
        slot = self._free_slot()
        base = s.slots_off + slot * s.stride
        gen = s._u64(base)
        odd = gen + 1 if gen % 2 == 0 else gen + 2
        s._put_u64(base, odd)  # the slot is being written
        seq = s._u64(_WRITER_SEQ) + 1
        s._put_u64(_WRITER_SEQ, seq)
        struct.pack_into("<QQqqIIIIqI", s.mm, base + 8, seq, epoch, start_step, obs_step, n, s.D,
                         prefix_len, exec_offset, time.monotonic_ns(), 9)
        s.mm[base + s.rows_off: base + s.rows_off + rows.nbytes] = rows.tobytes()
        s.mm[base + s.mask_off: base + s.mask_off + s.D] = m.tobytes()
        s._put_u64(base, odd + 1)  # complete
        s._put_u64(_LATEST, (seq << 8) | slot)
        self.heartbeat()
        return seq
