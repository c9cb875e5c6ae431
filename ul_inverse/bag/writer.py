"""An MCAP writer for ROS 2 bags that rosbag2 (Jazzy) and Foxglove open as they are.

Profile ``ros2``; one schema per type (encoding ``ros2msg``, full text with dependencies);
one channel per topic (message encoding ``cdr``, metadata ``offered_qos_profiles`` and
``topic_type_hash``); messages in chunks with CRCs and message indexes; at close, the
``rosbag2`` metadata record, statistics and the summary (schemas, channels, chunk and
metadata indexes, summary offsets) with its CRC.

Files that must survive (STYLE.md point 8):

- a bag is never overwritten: the file is created exclusively (``BagExistsError``);
- ``close()`` is safe to call twice (and from ``with``);
- the open chunk is closed and written out every ``flush_period`` seconds or
  ``flush_messages`` messages (whichever first), so a killed process leaves a file whose
  every flushed chunk ``recover`` gets back: at most the last ``flush_period`` is lost;
- a full disk raises ``DiskFullError`` once; the file is cut back to the last complete
  chunk, and ``close()`` then finishes it (summary included) with what was written. For
  that, on Linux, room for the summary is kept allocated beyond the end of the file
  (``fallocate`` keep-size, see :class:`_Reserve`) and released when it is needed or at
  close.
"""
from __future__ import annotations

import errno
import os
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Iterable, Protocol

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message,
                          MessageIndex, Metadata, MetadataIndex, Schema, Statistics,
                          SummaryOffset)

from .errors import BagError, BagExistsError, DiskFullError
from .metadata import METADATA_KEY, METADATA_NAME, BagSummary, Topic, serialized_metadata
from .qos import dump_profiles
from .schemas import MessageDefinition, message_definition

MAGIC = b'\x89MCAP0\r\n'
PROFILE = 'ros2'
LIBRARY = 'ul_inverse bag writer (mcap records)'
# close the open chunk after this many bytes of records (rosbag2's default is 768 KiB)
CHUNK_SIZE = 768 * 1024
# ... or after this long since the last flush [s]: bounds what a killed process loses
FLUSH_PERIOD_S = 0.5
# ... or after this many messages
FLUSH_MESSAGES = 300
# chunk compression: none (rosbag2's default) or lz4 (zstd needs a module not installed here)
COMPRESSIONS = ('', 'lz4')
BAG_SUFFIX = '.mcap'
_DISK_FULL = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG}
# room kept for finishing the file: this much plus twice the estimated summary [bytes]
RESERVE_BASE = 64 * 1024
_FALLOC_FL_KEEP_SIZE = 0x01


class _Reserve:
    """Disk space allocated beyond the end of the file (Linux ``fallocate`` with
    FALLOC_FL_KEEP_SIZE: the file's size does not change, readers see nothing), so that
    when the disk fills up the summary can still be written: ``release()`` frees it
    first. Where ``fallocate`` is missing or unsupported, it does nothing."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.end = 0            # reserved up to this offset
        self._fallocate = None
        try:
            import ctypes
            import ctypes.util
            libc = ctypes.CDLL(ctypes.util.find_library('c') or None, use_errno=True)
            fallocate = libc.fallocate
            fallocate.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int64, ctypes.c_int64]
            fallocate.restype = ctypes.c_int
            self._fallocate = fallocate
            self._ctypes = ctypes
        except (OSError, AttributeError):
            pass

    def _call(self, mode: int, offset: int, length: int) -> int:
        """0, or the errno of the failure."""
        if self._fallocate is None or length <= 0:
            return 0
        if self._fallocate(self.fd, mode, offset, length) == 0:
            return 0
        return self._ctypes.get_errno()

    def ensure(self, offset: int, length: int) -> None:
        """Have [offset, offset + length) allocated; OSError(ENOSPC) if the disk is full."""
        if self._fallocate is None or offset + length <= self.end:
            return
        err = self._call(_FALLOC_FL_KEEP_SIZE, offset, length)
        if err in _DISK_FULL:
            raise OSError(err, os.strerror(err))
        if err:                 # not supported here: go on without a reserve
            self._fallocate = None
            return
        self.end = offset + length

    def release(self, offset: int) -> None:
        """Free what is allocated beyond ``offset``, the end of the file: a truncation to
        the file's own size does that (ext4, xfs, tmpfs; a hole punched past the end of
        the file is ignored by ext4)."""
        if self.end > offset:
            try:
                os.ftruncate(self.fd, offset)
            except OSError:
                pass
        self.end = offset


@dataclass(frozen=True)
class WriterOptions:
    """How often to flush and how to pack chunks; see the module constants."""
    chunk_size: int = CHUNK_SIZE
    flush_period: float = FLUSH_PERIOD_S
    flush_messages: int = FLUSH_MESSAGES
    compression: str = ''
    fsync_on_close: bool = True

    def __post_init__(self) -> None:
        if self.compression not in COMPRESSIONS:
            raise ValueError(f'WriterOptions: compression must be one of {COMPRESSIONS}, '
                             f'got {self.compression!r}')
        if self.chunk_size <= 0 or self.flush_messages <= 0 or self.flush_period <= 0:
            raise ValueError('WriterOptions: chunk_size, flush_messages and flush_period '
                             'must be positive')


class BagSink(Protocol):
    """What a recorder writes into; :class:`BagWriter` is the MCAP one."""
    failed: BagError | None

    def add_topic(self, topic: Topic, definition: MessageDefinition | None = None) -> int: ...

    def write(self, channel: int | str, data: bytes, log_time: int,
              publish_time: int | None = None, sequence: int = 0) -> None: ...

    def maybe_flush(self, now: float | None = None) -> bool: ...

    def close(self) -> None: ...


@dataclass
class _Chunk:
    """The chunk being filled: its records and per-channel message index."""
    records: RecordBuilder = field(default_factory=RecordBuilder)
    index: dict[int, list[tuple[int, int]]] = field(default_factory=dict)
    start: int = 0
    end: int = 0
    count: int = 0
    per_channel: dict[int, int] = field(default_factory=dict)

    def add(self, message: Message) -> None:
        if self.count == 0:
            self.start = self.end = message.log_time
        self.start = min(self.start, message.log_time)
        self.end = max(self.end, message.log_time)
        self.index.setdefault(message.channel_id, []).append(
            (message.log_time, self.records.count))
        self.per_channel[message.channel_id] = self.per_channel.get(message.channel_id, 0) + 1
        self.count += 1
        message.write(self.records)


def timestamp_name(prefix: str, when: float | None = None) -> str:
    """``<prefix>-YYYYmmdd-HHMMSS.mcap`` (local time)."""
    stamp = time.strftime('%Y%m%d-%H%M%S', time.localtime(time.time() if when is None else when))
    return f'{prefix}-{stamp}{BAG_SUFFIX}'


def _create_exclusive(path: Path) -> BinaryIO:
    path.parent.mkdir(parents=True, exist_ok=True)
    return open(path, 'xb', buffering=0)


def create_bag_file(path: str | os.PathLike | None = None, *, prefix: str = 'bag'
                    ) -> tuple[Path, BinaryIO]:
    """Create a new, empty bag file and open it for writing; never replaces a file.

    ``path`` None: a new name ``<prefix>-<time>[-N].mcap`` in ``bags_dir()``; an existing
    directory: the same inside it; otherwise exactly that file (``.mcap`` appended when it
    has another suffix), which must not exist yet (``BagExistsError``).
    """
    from ..paths import bags_dir
    target = Path(path) if path is not None else None
    try:
        if target is None or target.is_dir():
            folder = bags_dir() if target is None else target
            base = timestamp_name(prefix)
            for n in range(1000):
                name = base if n == 0 else base[:-len(BAG_SUFFIX)] + f'-{n}{BAG_SUFFIX}'
                try:
                    return folder / name, _create_exclusive(folder / name)
                except FileExistsError:
                    continue
            raise BagExistsError(f'{folder}: no free bag name for {base}')
        if target.suffix != BAG_SUFFIX:
            target = target.with_name(target.name + BAG_SUFFIX)
        try:
            return target, _create_exclusive(target)
        except FileExistsError as exc:
            raise BagExistsError(f'{target} already exists (a bag is never overwritten; '
                                 'choose another name)') from exc
    except BagError:
        raise
    except OSError as exc:
        raise BagError(f'{target or bags_dir()}: cannot create the bag ({exc.strerror or exc})'
                       ) from exc


class BagWriter:
    """Writes one MCAP bag. ``add_topic`` then ``write``; ``close`` (or ``with``) at the end.

    Times are nanoseconds since the epoch. Not thread-safe: call from one thread.
    """

    def __init__(self, path: str | os.PathLike | None = None, *, prefix: str = 'bag',
                 options: WriterOptions | None = None,
                 custom_data: dict[str, str] | None = None) -> None:
        self.options = options or WriterOptions()
        self.custom_data = dict(custom_data or {})
        self.path, self._file = create_bag_file(path, prefix=prefix)
        self._reserve = _Reserve(self._file.fileno())
        self._summary_bytes = 0     # schema + channel records, for the reserve estimate
        self._offset = 0            # bytes safely in the file
        self._crc = 0               # data section CRC up to _offset
        self._pending = RecordBuilder()     # schema/channel records not yet written
        self._chunk = _Chunk()
        self._schemas: dict[str, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._topics: dict[str, tuple[int, Topic]] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}
        self._start_time: int | None = None
        self._end_time = 0
        self._last_flush = time.monotonic()
        self.failed: BagError | None = None
        self.lost = 0                # messages accepted but not written (disk full)
        self.closed = False
        self.complete = False        # True once close() wrote the summary
        start = RecordBuilder()
        Header(profile=PROFILE, library=LIBRARY).write(start)
        try:
            self._write(MAGIC + start.end())
        except BagError:        # not even the header fits: leave no empty file behind
            self.closed = True
            self._file.close()
            self.path.unlink(missing_ok=True)
            raise

    # --- topics and messages ------------------------------------------------------------

    def add_topic(self, topic: Topic, definition: MessageDefinition | None = None) -> int:
        """Register ``topic`` (once; again with the same type returns the same channel id)."""
        self._check_open()
        known = self._topics.get(topic.name)
        if known is not None:
            if known[1].type != topic.type:
                raise ValueError(f'add_topic: {topic.name} is already recorded as '
                                 f'{known[1].type}, not {topic.type}')
            return known[0]
        schema = self._schemas.get(topic.type)
        if schema is None:
            definition = definition or message_definition(topic.type)
            schema = Schema(id=len(self._schemas) + 1, name=topic.type,
                            encoding=definition.encoding, data=definition.text.encode('utf-8'))
            self._schemas[topic.type] = schema
            schema.write(self._pending)
            self._summary_bytes += len(schema.data) + len(schema.name) + 32
        metadata = {'offered_qos_profiles': dump_profiles(topic.offered_qos_profiles),
                    'topic_type_hash': topic.type_hash}
        channel = Channel(id=len(self._channels) + 1, topic=topic.name,
                          message_encoding=topic.serialization_format,
                          metadata=metadata, schema_id=schema.id)
        self._channels[channel.id] = channel
        channel.write(self._pending)
        self._topics[topic.name] = (channel.id, topic)
        # the channel in the summary, and its topic in the rosbag2 metadata record
        self._summary_bytes += 2 * sum(map(len, metadata.values())) + 2 * len(topic.name) + 600
        return channel.id

    def channel_id(self, topic_name: str) -> int:
        try:
            return self._topics[topic_name][0]
        except KeyError:
            raise ValueError(f'{topic_name}: not a topic of this bag (add_topic first)') from None

    def write(self, channel: int | str, data: bytes, log_time: int,
              publish_time: int | None = None, sequence: int = 0) -> None:
        """Add one serialized (CDR) message; ``channel`` is an id or a topic name."""
        self._check_open()
        channel_id = self.channel_id(channel) if isinstance(channel, str) else channel
        if channel_id not in self._channels:
            raise ValueError(f'write: unknown channel id {channel_id}')
        self._chunk.add(Message(channel_id=channel_id, sequence=sequence & 0xFFFFFFFF,
                                log_time=log_time,
                                publish_time=log_time if publish_time is None else publish_time,
                                data=bytes(data)))
        self.maybe_flush()

    # --- flushing -------------------------------------------------------------------------

    def maybe_flush(self, now: float | None = None) -> bool:
        """Flush when the chunk is big, old or numerous enough; True if it flushed."""
        if self.closed or self.failed is not None or self._chunk.count == 0:
            return False
        now = time.monotonic() if now is None else now
        o = self.options
        if (self._chunk.count >= o.flush_messages or self._chunk.records.count >= o.chunk_size
                or now - self._last_flush >= o.flush_period):
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Write the open chunk (and new schemas/channels) to the file now."""
        self._check_open()
        chunk = self._chunk
        self._last_flush = time.monotonic()
        if chunk.count == 0:
            if self._pending.count:
                self._write(self._pending.end())
            return
        self._chunk = _Chunk()
        blob = RecordBuilder()
        pending = self._pending.end()
        data = chunk.records.end()
        compressed = _compress(data, self.options.compression)
        chunk_offset = self._offset + len(pending)
        Chunk(compression=self.options.compression, data=compressed,
              message_start_time=chunk.start, message_end_time=chunk.end,
              uncompressed_crc=zlib.crc32(data), uncompressed_size=len(data)).write(blob)
        chunk_length = blob.count
        offsets: dict[int, int] = {}
        for channel_id, entries in chunk.index.items():
            offsets[channel_id] = chunk_offset + blob.count
            MessageIndex(channel_id=channel_id, records=entries).write(blob)
        body = blob.end()
        try:
            self._write(pending + body)
        except BagError:
            self.lost += chunk.count
            raise
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=chunk.start, message_end_time=chunk.end,
            chunk_start_offset=chunk_offset, chunk_length=chunk_length,
            message_index_offsets=offsets, message_index_length=len(body) - chunk_length,
            compression=self.options.compression, compressed_size=len(compressed),
            uncompressed_size=len(data)))
        for channel_id, n in chunk.per_channel.items():
            self._counts[channel_id] = self._counts.get(channel_id, 0) + n
        self._start_time = chunk.start if self._start_time is None else min(self._start_time,
                                                                            chunk.start)
        self._end_time = max(self._end_time, chunk.end)

    def reserve_size(self) -> int:
        """Room to keep for the metadata record, DataEnd, summary and footer [bytes]."""
        return RESERVE_BASE + 2 * (self._summary_bytes + 120 * (len(self._chunk_indexes) + 1))

    def _write(self, blob: bytes, *, keep_reserve: bool = True) -> None:
        """Append ``blob`` entirely, or cut the file back to where it was and raise.

        With ``keep_reserve``, first make sure that the blob and the room to finish the
        file after it are allocated: a full disk then fails here, before any byte of the
        blob, and the room reserved before is released for ``close``."""
        if self.failed is not None:
            raise self.failed
        view = memoryview(blob)
        try:
            if keep_reserve:
                self._reserve.ensure(self._offset, len(blob) + self.reserve_size())
            else:
                self._reserve.release(self._offset)
            while view:
                n = self._file.write(view)
                if not n:
                    raise OSError(errno.EIO, 'write returned 0')
                view = view[n:]
        except OSError as exc:
            self._cut_back()
            if exc.errno in _DISK_FULL:
                self.failed = DiskFullError(f'{self.path}: disk full ({exc.strerror}); kept '
                                            f'the {self.message_count} messages written before')
            else:
                self.failed = BagError(f'{self.path}: write failed ({exc.strerror or exc})')
            raise self.failed from exc
        self._offset += len(blob)
        self._crc = zlib.crc32(blob, self._crc)

    def _cut_back(self) -> None:
        try:
            self._file.truncate(self._offset)
            self._file.seek(self._offset)
        except OSError:     # nothing more can be done; recover reads up to the break
            pass
        self._reserve.release(self._offset)

    # --- state ----------------------------------------------------------------------------

    @property
    def message_count(self) -> int:
        """Messages safely in the file (flushed)."""
        return sum(self._counts.values())

    @property
    def pending_count(self) -> int:
        """Messages accepted but not flushed yet."""
        return self._chunk.count

    def topic_counts(self) -> dict[str, int]:
        """Flushed messages per topic name."""
        return {name: self._counts.get(cid, 0) for name, (cid, _) in self._topics.items()}

    @property
    def topics(self) -> list[Topic]:
        return [topic for _, topic in self._topics.values()]

    def _check_open(self) -> None:
        if self.closed:
            raise BagError(f'{self.path}: the bag is closed')
        if self.failed is not None:
            raise self.failed

    def summary(self) -> BagSummary:
        return BagSummary(
            file_name=self.path.name, start_time=self._start_time or 0,
            end_time=self._end_time, message_count=self.message_count,
            topics=[(topic, self._counts.get(cid, 0)) for cid, topic in self._topics.values()],
            custom_data=self.custom_data)

    # --- closing --------------------------------------------------------------------------

    def close(self) -> None:
        """Flush, write the metadata record, statistics and summary, and close the file.

        Safe to call twice. After a disk-full error it still tries to finish the file
        with what was written; if even that fails, the file ends at the last complete
        chunk (``recover`` makes it whole) and the error is raised again.
        """
        if self.closed:
            return
        self.closed = True
        error: BagError | None = None
        try:
            if self.failed is None:
                self._chunk_flush_on_close()
            else:
                self.lost += self._chunk.count
                self._chunk = _Chunk()
            self.failed = None
            self._finish()
            self.complete = True
        except BagError as exc:
            error = exc
        finally:
            self._close_file()
        if error is not None:
            raise error

    def _chunk_flush_on_close(self) -> None:
        if self._chunk.count or self._pending.count:
            self.closed = False
            try:
                self.flush()
            finally:
                self.closed = True

    def _finish(self) -> None:
        data_end = RecordBuilder()
        metadata = Metadata(name=METADATA_NAME,
                            metadata={METADATA_KEY: serialized_metadata(self.summary())})
        metadata.write(data_end)
        metadata_length = data_end.count
        metadata_offset = self._offset
        self._write(data_end.end(), keep_reserve=False)
        self._metadata_indexes.append(MetadataIndex(offset=metadata_offset,
                                                    length=metadata_length,
                                                    name=METADATA_NAME))
        end = RecordBuilder()
        DataEnd(data_section_crc=self._crc).write(end)
        self._write(end.end(), keep_reserve=False)
        self._write(self._summary_and_footer(), keep_reserve=False)

    def _summary_and_footer(self) -> bytes:
        summary_start = self._offset
        b = RecordBuilder()
        groups: list[SummaryOffset] = []

        def group(opcode: Opcode, records: Iterable) -> None:
            start = b.count
            for record in records:
                record.write(b)
            if b.count > start:
                groups.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                            group_length=b.count - start))

        group(Opcode.SCHEMA, self._schemas.values())
        group(Opcode.CHANNEL, self._channels.values())
        group(Opcode.STATISTICS, [Statistics(
            message_count=self.message_count, schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=0,
            metadata_count=len(self._metadata_indexes), chunk_count=len(self._chunk_indexes),
            message_start_time=self._start_time or 0, message_end_time=self._end_time,
            channel_message_counts={cid: self._counts.get(cid, 0) for cid in self._channels})])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + b.count
        for g in groups:
            g.write(b)
        summary = b.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(bytes([Opcode.FOOTER]) + (20).to_bytes(8, 'little')
                         + summary_start.to_bytes(8, 'little')
                         + summary_offset_start.to_bytes(8, 'little'), crc)
        footer = RecordBuilder()
        Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
               summary_crc=crc).write(footer)
        return summary + footer.end() + MAGIC

    def _close_file(self) -> None:
        self._reserve.release(self._offset)
        try:
            if self.options.fsync_on_close and self.complete:
                os.fsync(self._file.fileno())
        except OSError:
            pass
        finally:
            try:
                self._file.close()
            except OSError:
                pass

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _compress(data: bytes, compression: str) -> bytes:
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.compress(data)
    return data
