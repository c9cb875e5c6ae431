"""``ul-inverse recover BROKEN.mcap [-o FIXED.mcap]``: rebuild a bag whose writer was killed.

Reads the file's records in order from the start with mcap's ``StreamReader`` (schemas,
channels, chunks — each chunk checked against its CRC before any of its messages is taken —
and messages outside chunks) until the first record that is cut off or damaged, then writes
every message read so far into a new, complete bag (summary, statistics, ``rosbag2``
metadata). The source is never modified; the output never replaces a file (default
``<name>.recovered.mcap`` beside it, or ``-N`` added).
"""
from __future__ import annotations

import argparse
import os
import struct
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import BinaryIO, Iterator, Sequence

from mcap.exceptions import EndOfFile
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import MCAP0_MAGIC as MAGIC

from .bagfile import BAG_SUFFIX
from .errors import BagError, BagExistsError, BagFormatError
from .reader import topic_from_channel
from .schemas import MessageDefinition
from .writer import BagWriter, WriterOptions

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


class _Exact:
    """The source as ``StreamReader`` reads it, but a read that the end of the file cuts
    short raises ``EndOfFile``: mcap takes a short read as a short record."""

    def __init__(self, f: BinaryIO) -> None:
        self._f = f

    def read(self, n: int) -> bytes:
        data = self._f.read(n)
        if len(data) < n:
            raise EndOfFile()
        return data


def default_output(source: Path) -> Path:
    """``<stem>.recovered.mcap`` beside ``source``, or ``.recovered-N`` if that exists."""
    base = source.with_name(source.stem + RECOVERED_SUFFIX + BAG_SUFFIX)
    candidate, n = base, 1
    while candidate.exists():
        candidate = base.with_name(f'{source.stem}{RECOVERED_SUFFIX}-{n}{BAG_SUFFIX}')
        n += 1
    return candidate


def _chunk_records(chunk: Chunk) -> list:
    """The records of a chunk, its CRC checked (mcap's ``breakup_chunk``; zstd by
    ``backports.zstd`` where mcap's ``zstandard`` is not installed)."""
    if chunk.compression == 'zstd':
        try:
            import zstandard  # noqa: F401  (mcap decompresses with it)
        except ImportError:
            from backports import zstd
            chunk = replace(chunk, compression='', data=zstd.decompress(chunk.data))
    return breakup_chunk(chunk, validate_crc=True)


def _why_stopped(f: BinaryIO, offset: int, size: int, exc: Exception) -> str:
    """Why the record at ``offset`` could not be read."""
    if offset == size and isinstance(exc, EndOfFile):
        return 'end of file (no summary: the writer was stopped)'
    if size - offset < _RECORD_HEADER.size:
        return f'record header cut off at byte {offset}'
    _, length = _RECORD_HEADER.unpack(os.pread(f.fileno(), _RECORD_HEADER.size, offset))
    if offset + _RECORD_HEADER.size + length > size:
        return f'record cut off at byte {offset}'
    text = str(exc) if isinstance(exc, (ValueError, EOFError)) else f'{type(exc).__name__}: {exc}'
    return f'damaged record at byte {offset} ({text})'


def scan_records(f: BinaryIO, size: int, scan: _Scan) -> Iterator[Message]:
    """The messages of every intact record of an MCAP file, in file order.

    Updates ``scan`` (schemas, channels, chunk count, offset of the first unread byte,
    why it stopped) as it goes.
    """
    if f.read(len(MAGIC)) != MAGIC:
        raise BagFormatError(f'{getattr(f, "name", "input")}: not an MCAP file (bad magic)')
    scan.offset = len(MAGIC)
    records = StreamReader(_Exact(f), skip_magic=True, emit_chunks=True).records
    while True:                 # the records end with DataEnd and Footer, or an error
        try:
            record = next(records)
            inner = _chunk_records(record) if isinstance(record, Chunk) else [record]
        except Exception as exc:    # lz4/zstd raise their own types on damaged data
            scan.stopped = _why_stopped(f, scan.offset, size, exc)
            return
        if isinstance(record, (DataEnd, Footer)):
            scan.stopped = 'end of data'
            return
        scan.chunks += isinstance(record, Chunk)
        for item in inner:
            if isinstance(item, Schema):
                scan.schemas[item.id] = item
            elif isinstance(item, Channel):
                scan.channels[item.id] = item
            elif isinstance(item, Message):
                yield item
        scan.offset = f.tell()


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
