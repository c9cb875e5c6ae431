"""``ul-inverse recover BROKEN.mcap [-o FIXED.mcap]``: rebuild a bag whose writer was killed.

Reads the file's records in order from the start (schemas, channels, chunks — each
chunk checked against its length and CRC before any of its messages is taken — and
messages outside chunks) until the first record that is cut off or damaged, then writes
every message read so far into a new, complete bag (summary, statistics, ``rosbag2``
metadata). The source is never modified; the output never replaces a file (default
``<name>.recovered.mcap`` beside it, or ``-N`` added).
"""
from __future__ import annotations

import argparse
import io
import os
import struct
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Sequence

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema

from .errors import BagError, BagExistsError, BagFormatError
from .reader import topic_from_channel
from .schemas import MessageDefinition
from .writer import BAG_SUFFIX, MAGIC, BagWriter, WriterOptions

PROG = 'ul-inverse recover'
RECOVERED_SUFFIX = '.recovered'
_RECORD_HEADER = struct.Struct('<BQ')
# output chunks are closed by size only: the whole file is written in one go
_OUTPUT_OPTIONS = WriterOptions(flush_period=1e9, flush_messages=10**9, fsync_on_close=True)


@dataclass(frozen=True)
class RecoverResult:
    """What ``recover`` got back: counts, and where and why reading stopped."""
    source: Path
    output: Path
    messages: int
    topics: dict[str, int]
    chunks: int
    read_bytes: int           # bytes of the source that held intact records
    source_bytes: int
    stopped: str              # 'end of data' for a complete source, else what was found
    skipped: int = 0          # messages on channels without a schema (not copied)

    @property
    def complete_source(self) -> bool:
        return self.stopped == 'end of data'


@dataclass
class _Scan:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunks: int = 0
    offset: int = 0
    stopped: str = 'end of file'


def default_output(source: Path) -> Path:
    """``<stem>.recovered.mcap`` beside ``source``, or ``.recovered-N`` if that exists."""
    base = source.with_name(source.stem + RECOVERED_SUFFIX + BAG_SUFFIX)
    candidate, n = base, 1
    while candidate.exists():
        candidate = base.with_name(f'{source.stem}{RECOVERED_SUFFIX}-{n}{BAG_SUFFIX}')
        n += 1
    return candidate


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == '':
        return chunk.data
    if chunk.compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(chunk.data)
    if chunk.compression == 'zstd':
        try:
            import zstandard
            return zstandard.ZstdDecompressor().decompress(
                chunk.data, max_output_size=chunk.uncompressed_size)
        except ImportError:
            from backports import zstd
            return zstd.decompress(chunk.data)
    raise ValueError(f'unsupported chunk compression {chunk.compression!r}')


def _inner_records(chunk: Chunk) -> list[Schema | Channel | Message]:
    """The schema, channel and message records of a chunk, all or none (ValueError)."""
    data = _decompress(chunk)
    if len(data) != chunk.uncompressed_size:
        raise ValueError(f'chunk size {len(data)} != {chunk.uncompressed_size}')
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError('chunk CRC mismatch')
    records: list[Schema | Channel | Message] = []
    pos = 0
    while pos < len(data):
        if pos + _RECORD_HEADER.size > len(data):
            raise ValueError('record header cut off inside a chunk')
        opcode, length = _RECORD_HEADER.unpack_from(data, pos)
        pos += _RECORD_HEADER.size
        if pos + length > len(data):
            raise ValueError('record cut off inside a chunk')
        record = _parse(opcode, data[pos:pos + length])
        if record is not None:
            records.append(record)
        pos += length
    return records


def _parse(opcode: int, body: bytes) -> Schema | Channel | Message | Chunk | None:
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.SCHEMA:
        return Schema.read(stream)
    if opcode == Opcode.CHANNEL:
        return Channel.read(stream)
    if opcode == Opcode.MESSAGE:
        return Message.read(stream, len(body))
    if opcode == Opcode.CHUNK:
        chunk = Chunk.read(stream)
        if len(chunk.data) != struct.unpack_from('<Q', body, 8 * 3 + 4 + 4 + len(
                chunk.compression.encode()))[0]:
            raise ValueError('chunk data cut off')
        return chunk
    return None


def scan_records(f, size: int, scan: _Scan) -> Iterator[Message]:
    """The messages of every intact record of an MCAP file, in file order.

    Updates ``scan`` (schemas, channels, chunk count, offset of the first unread byte,
    why it stopped) as it goes.
    """
    if f.read(len(MAGIC)) != MAGIC:
        raise BagFormatError(f'{getattr(f, "name", "input")}: not an MCAP file (bad magic)')
    scan.offset = len(MAGIC)
    while True:
        head = f.read(_RECORD_HEADER.size)
        if len(head) == 0:
            scan.stopped = 'end of file (no summary: the writer was stopped)'
            return
        if len(head) < _RECORD_HEADER.size:
            scan.stopped = f'record header cut off at byte {scan.offset}'
            return
        opcode, length = _RECORD_HEADER.unpack(head)
        if scan.offset + _RECORD_HEADER.size + length > size:
            scan.stopped = f'record cut off at byte {scan.offset}'
            return
        if opcode in (Opcode.DATA_END, Opcode.FOOTER):
            scan.stopped = 'end of data'
            return
        body = f.read(length)
        try:
            record = _parse(opcode, body)
            inner = _inner_records(record) if isinstance(record, Chunk) else [record]
        except (ValueError, struct.error, UnicodeDecodeError, EOFError, RuntimeError) as exc:
            scan.stopped = f'damaged record at byte {scan.offset} ({exc})'
            return
        except Exception as exc:    # lz4/zstd raise their own types on damaged data
            scan.stopped = f'damaged record at byte {scan.offset} ({type(exc).__name__}: {exc})'
            return
        if isinstance(record, Chunk):
            scan.chunks += 1
        for item in inner:
            if isinstance(item, Schema):
                scan.schemas[item.id] = item
            elif isinstance(item, Channel):
                scan.channels[item.id] = item
            elif isinstance(item, Message):
                yield item
        scan.offset += _RECORD_HEADER.size + length


def recover(source: str | os.PathLike, output: str | os.PathLike | None = None
            ) -> RecoverResult:
    """Rebuild ``source`` into a new complete bag ``output``; see the module docstring."""
    src = Path(source)
    try:
        size = src.stat().st_size
        f = open(src, 'rb')
    except OSError as exc:
        raise BagError(f'{src}: cannot open ({exc.strerror or exc})') from exc
    out = Path(output) if output is not None else default_output(src)
    if out.suffix != BAG_SUFFIX:
        out = out.with_name(out.name + BAG_SUFFIX)
    if out.exists():
        f.close()
        raise BagExistsError(f'{out} already exists (a bag is never overwritten; choose '
                             'another name with -o)')
    scan = _Scan()
    skipped = 0
    with f:
        messages = scan_records(f, size, scan)
        first = next(messages, None)     # a non-MCAP source fails here, before any output
        writer = BagWriter(out, options=_OUTPUT_OPTIONS)
        ids: dict[int, int] = {}
        try:
            for message in ([first] if first is not None else []):
                skipped += _copy(writer, scan, ids, message)
            for message in messages:
                skipped += _copy(writer, scan, ids, message)
        finally:
            writer.close()
    return RecoverResult(source=src, output=writer.path, messages=writer.message_count,
                         topics={k: v for k, v in writer.topic_counts().items()},
                         chunks=scan.chunks, read_bytes=scan.offset, source_bytes=size,
                         stopped=scan.stopped, skipped=skipped)


def _copy(writer: BagWriter, scan: _Scan, ids: dict[int, int], message: Message) -> int:
    """Write one message into ``writer`` (registering its topic first); 1 if skipped."""
    target = ids.get(message.channel_id)
    if target is None:
        channel = scan.channels.get(message.channel_id)
        schema = scan.schemas.get(channel.schema_id) if channel else None
        if channel is None or schema is None:
            return 1
        definition = MessageDefinition(schema.name, schema.encoding,
                                       schema.data.decode('utf-8', 'replace'))
        target = writer.add_topic(topic_from_channel(channel, schema), definition)
        ids[message.channel_id] = target
    writer.write(target, message.data, message.log_time, message.publish_time,
                 message.sequence)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description='Rebuild a bag whose writer was '
                                'killed, keeping every message that reached the disk.')
    p.add_argument('bag', metavar='BROKEN.mcap')
    p.add_argument('-o', '--output', metavar='FIXED.mcap',
                   help='output bag (default: BROKEN.recovered.mcap; never overwritten)')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        result = recover(args.bag, args.output)
    except BagError as exc:
        print(f'{PROG}: {exc}', file=sys.stderr)
        return 1
    print(result.output)
    lost = result.source_bytes - result.read_bytes
    print(f'{PROG}: {result.messages} messages on {len(result.topics)} topics '
          f'({result.chunks} chunks) into {result.output}; read {result.read_bytes} of '
          f'{result.source_bytes} bytes, stopped at: {result.stopped}'
          + (f'; {lost} bytes after that not usable' if lost and not result.complete_source
             else '')
          + (f'; {result.skipped} messages without a schema left out' if result.skipped else ''),
          file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
