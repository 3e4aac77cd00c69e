"""A chunk-queue writer written from docs/queue.md alone (not from tools/drift_shm.py).

Usage: docs_writer.py SHM_NAME LIBDRIFT_SHM_ATOMICS

A scenario driven by its parent over stdin/stdout, one line each way:
  -> "leased TOKEN"      took the lease
  -> "published N"       N chunks published (holding the robot's current pose)
  -> "quiet"             stops heartbeating; waits for a line on stdin
  <- any line            (the parent took the lease meanwhile)
  -> "lost TOKEN"        the lease token is no longer ours (the documented re-check)
  -> "forced SEQ"        published one chunk anyway, stamped with the old token
  -> "refused"           taking the lease again is refused: the new holder is fresh
"""
import ctypes
import mmap
import os
import struct
import sys
import time

# Segment header (docs/queue.md, "Segment header").
H_OFF, D_OFF, CAP_OFF = 16, 20, 24
STATE_OFF, TEL_OFF, SLOTS_OFF, STRIDE_OFF, ROWS_OFF, MASK_OFF = 48, 56, 64, 72, 80, 88
EPOCH, WRITER_PID, HB_NS, WRITER_SEQ, LEASE_COUNT, LEASE_TOKEN, LEASE_TIMEOUT = (
    128, 192, 200, 208, 216, 224, 232)
LATEST, HAZARD0, HAZARD1 = 256, 320, 324
# Telemetry block: current_step; state block: seq, joints, position[].
T_CURRENT_STEP = 128
S_SEQ, S_JOINTS, S_POSITION = 0, 32, 40


def say(line):
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


def main():
    name, libpath = sys.argv[1], sys.argv[2]
    lib = ctypes.CDLL(libpath)
    vp, u64, u32 = ctypes.c_void_p, ctypes.c_uint64, ctypes.c_uint32
    lib.drift_load_u64.argtypes, lib.drift_load_u64.restype = [vp], u64
    lib.drift_load_u32.argtypes, lib.drift_load_u32.restype = [vp], u32
    lib.drift_store_u64.argtypes = [vp, u64]
    lib.drift_store_u32.argtypes = [vp, u32]
    lib.drift_store_release_u64.argtypes = [vp, u64]
    lib.drift_cas_u64.argtypes, lib.drift_cas_u64.restype = [vp, u64, u64], ctypes.c_int
    lib.drift_fetch_add_u64.argtypes, lib.drift_fetch_add_u64.restype = [vp, u64], u64
    lib.drift_monotonic_ns.restype = ctypes.c_int64

    fd = os.open("/dev/shm/" + name.lstrip("/"), os.O_RDWR)
    mm = mmap.mmap(fd, os.fstat(fd).st_size)
    os.close(fd)
    base = ctypes.addressof(ctypes.c_char.from_buffer(mm))

    def q(fmt, off):
        return struct.unpack_from(fmt, mm, off)[0]

    horizon, dims, capacity = q("<I", H_OFF), q("<I", D_OFF), q("<I", CAP_OFF)
    state, tel, slots = q("<Q", STATE_OFF), q("<Q", TEL_OFF), q("<Q", SLOTS_OFF)
    stride, rows_off, mask_off = q("<Q", STRIDE_OFF), q("<Q", ROWS_OFF), q("<Q", MASK_OFF)

    def now():
        return lib.drift_monotonic_ns()

    def timeout_ns():
        t = struct.unpack_from("<q", mm, LEASE_TIMEOUT)[0]
        return t if t > 0 else 1_000_000_000

    def take_lease():
        seen = lib.drift_load_u64(base + LEASE_TOKEN)
        age = now() - struct.unpack_from("<q", mm, HB_NS)[0]
        if seen != 0 and age < timeout_ns():
            return 0
        token = lib.drift_fetch_add_u64(base + LEASE_COUNT, 1) + 1
        lib.drift_store_u64(base + HB_NS, now())
        if not lib.drift_cas_u64(base + LEASE_TOKEN, seen, token):
            return 0
        lib.drift_store_u32(base + WRITER_PID, os.getpid())
        return token

    def heartbeat():
        lib.drift_store_u64(base + HB_NS, now())

    def pose():
        while True:
            s1 = lib.drift_load_u64(base + state + S_SEQ)
            n = q("<I", state + S_JOINTS)
            p = struct.unpack_from(f"<{n}d", mm, state + S_POSITION)
            if s1 % 2 == 0 and lib.drift_load_u64(base + state + S_SEQ) == s1:
                return p

    next_slot = [0]

    def publish(token, rows_n):
        latest = lib.drift_load_u64(base + LATEST)
        busy = {lib.drift_load_u32(base + HAZARD0), lib.drift_load_u32(base + HAZARD1)}
        if latest:
            busy.add(latest & 0xFF)
        slot = next(s for s in ((next_slot[0] + i) % capacity for i in range(capacity))
                    if s not in busy)
        next_slot[0] = (slot + 1) % capacity
        at = slots + slot * stride
        gen = lib.drift_load_u64(base + at)
        odd = gen + 1 if gen % 2 == 0 else gen + 2
        lib.drift_store_u64(base + at, odd)
        lib.drift_fence_release()
        seq = lib.drift_fetch_add_u64(base + WRITER_SEQ, 1) + 1
        k = struct.unpack_from("<q", mm, tel + T_CURRENT_STEP)[0]
        epoch = lib.drift_load_u64(base + EPOCH)
        struct.pack_into("<QQqqIIIIqI", mm, at + 8, seq, epoch, k + 1, k, rows_n, dims, 0, 0,
                         now(), 77)
        struct.pack_into("<Q", mm, at + 72, token)
        p = pose()
        struct.pack_into(f"<{rows_n * dims}f", mm, at + rows_off, *(list(p[:dims]) * rows_n))
        mm[at + mask_off: at + mask_off + dims] = b"\x01" * dims
        lib.drift_store_release_u64(base + at, odd + 1)
        lib.drift_store_u64(base + LATEST, (seq << 8) | slot)
        return seq

    token = take_lease()
    if token == 0:
        say("busy")
        return 1
    say(f"leased {token}")
    n = 0
    for _ in range(20):
        heartbeat()
        if lib.drift_load_u64(base + LEASE_TOKEN) != token:
            say("lost early")
            return 1
        publish(token, min(horizon, 25))
        n += 1
        time.sleep(0.05)
    say(f"published {n}")
    say("quiet")
    sys.stdin.readline()
    if lib.drift_load_u64(base + LEASE_TOKEN) == token:
        say("still ours")
        return 1
    say(f"lost {token}")
    say(f"forced {publish(token, min(horizon, 25))}")
    say("refused" if take_lease() == 0 else "took it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
