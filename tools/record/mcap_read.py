"""A small MCAP reader (https://mcap.dev/spec) for drift-rt's recordings: walks the data section
record by record, decompresses zstd chunks (python3-zstandard), checks every chunk's CRC32 and
the data section's CRC32, and yields (topic, log_time, data) per message. Written from the spec
for tools that must not depend on the C++ tree (the HDF5 converter)."""
import struct
import zlib

MAGIC = b"\x89MCAP0\r\n"
OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_ATTACHMENT, OP_DATA_END = 0x04, 0x05, 0x06, 0x09, 0x0F


class McapError(Exception):
    pass


def _str(b, at):
    (n,) = struct.unpack_from("<I", b, at)
    return b[at + 4:at + 4 + n].decode(), at + 4 + n


def _decompress(comp, payload, size):
    if comp == "":
        return payload
    if comp == "zstd":
        import zstandard  # python3-zstandard
        return zstandard.ZstdDecompressor().decompress(payload, max_output_size=size)
    raise McapError(f"unsupported chunk compression '{comp}'")


class Recording:
    """All messages of one MCAP file: .messages [(topic, log_time, bytes)], .attachments."""

    def __init__(self, path):
        with open(path, "rb") as f:
            b = f.read()
        if len(b) < 16 or b[:8] != MAGIC or b[-8:] != MAGIC:
            raise McapError(f"{path}: not a complete MCAP file (magic missing)")
        self.path = path
        self.channels = {}
        self.messages = []
        self.attachments = {}
        self.chunks = 0
        end = self._records(b, 8, len(b) - 8, False)
        if end is None:
            raise McapError(f"{path}: no DataEnd record")
        (want,) = struct.unpack_from("<I", b, end + 9)
        if want != 0 and zlib.crc32(b[:end]) != want:
            raise McapError(f"{path}: data section CRC mismatch")

    def _records(self, b, at, stop, in_chunk):
        while at < stop:
            op, n = struct.unpack_from("<BQ", b, at)
            body = b[at + 9:at + 9 + n]
            if len(body) != n:
                raise McapError(f"{self.path}: truncated record at {at}")
            if op == OP_DATA_END and not in_chunk:
                return at
            self._record(op, body)
            at += 9 + n
        return None

    def _record(self, op, c):
        if op == OP_CHANNEL:
            cid, _sid = struct.unpack_from("<HH", c, 0)
            topic, _ = _str(c, 4)
            self.channels[cid] = topic
        elif op == OP_MESSAGE:
            cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", c, 0)
            self.messages.append((self.channels[cid], log_time, bytes(c[22:])))
        elif op == OP_CHUNK:
            _t0, _t1, size, crc = struct.unpack_from("<QQQI", c, 0)
            comp, at = _str(c, 28)
            (plen,) = struct.unpack_from("<Q", c, at)
            raw = _decompress(comp, bytes(c[at + 8:at + 8 + plen]), size)
            if len(raw) != size or (crc != 0 and zlib.crc32(raw) != crc):
                raise McapError(f"{self.path}: chunk CRC or size mismatch")
            self.chunks += 1
            self._records(raw, 0, len(raw), True)
        elif op == OP_ATTACHMENT:
            name, at = _str(c, 16)
            _media, at = _str(c, at)
            (dlen,) = struct.unpack_from("<Q", c, at)
            data = bytes(c[at + 8:at + 8 + dlen])
            (crc,) = struct.unpack_from("<I", c, at + 8 + dlen)
            if crc != 0 and zlib.crc32(c[:at + 8 + dlen]) != crc:
                raise McapError(f"{self.path}: attachment '{name}' CRC mismatch")
            self.attachments[name] = data

    def topic(self, name):
        """The JSON messages of one topic, in file order."""
        import json
        return [json.loads(d) for t, _, d in self.messages if t == name]
