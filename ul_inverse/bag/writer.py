"""ROS 2 bags as MCAP files that rosbag2 (Jazzy) and Foxglove open as they are.

The file is written by mcap's :class:`mcap.writer.Writer`: profile ``ros2``; one schema
per type (encoding ``ros2msg``, full text with dependencies); one channel per topic
(message encoding ``cdr``, metadata ``offered_qos_profiles`` and ``topic_type_hash``);
messages in chunks with CRCs and message indexes, a schema or channel in the chunk of its
topic's first messages; at close the ``rosbag2`` metadata record, statistics and the
summary (schemas, channels, chunk and metadata indexes, summary offsets) with its CRC, and
the data section's CRC.

What is ours, the files that must survive:

- a bag is never overwritten: the file is created exclusively (``BagExistsError``);
- ``close()`` is safe to call twice (and from ``with``);
- messages wait here and go to mcap every ``flush_period`` seconds, ``flush_messages``
  messages or ``chunk_size`` bytes (whichever first); mcap writes them as a chunk, straight
  to the file (no buffer in between): a killed process leaves a file whose every flushed
  chunk ``recover`` gets back, so at most the last ``flush_period`` is lost;
- a full disk raises ``DiskFullError`` once, and ``close()`` still finishes the file
  (summary included) with what was written before: before a flush hands its messages to
  mcap, room for them and for finishing the file is allocated beyond the end of the file
  (Linux ``fallocate`` keep-size, :class:`~.bagfile.BagFile`). When that fails, nothing of the
  flush reached mcap or the file, and the room kept before is there for the summary.
  Where no room can be kept (no ``fallocate``), a write that fails cuts the file back to
  the last complete chunk; mcap's state is then no longer the file's, so ``close()``
  leaves the file there (``recover`` makes it whole) and raises the error again.
"""
from __future__ import annotations

import os
import time
from collections import Counter
from dataclasses import dataclass
from typing import Callable, Protocol

from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from .bagfile import DISK_FULL, BagFile, create_bag_file
from .errors import BagError, DiskFullError
from .metadata import METADATA_KEY, METADATA_NAME, BagSummary, Topic, serialized_metadata
from .qos import dump_profiles
from .schemas import MessageDefinition, message_definition

PROFILE = 'ros2'
LIBRARY = f'ul_inverse bag writer ({LIBRARY_IDENTIFIER})'
# close the open chunk after this many bytes of records (rosbag2's default is 768 KiB)
CHUNK_SIZE = 768 * 1024
# ... or after this long since the last flush [s]: bounds what a killed process loses
FLUSH_PERIOD_S = 0.5
# ... or after this many messages
FLUSH_MESSAGES = 300
# chunk compression: none (rosbag2's default) or lz4 (zstd needs a module not installed here)
COMPRESSIONS = ('', 'lz4')
_MCAP_COMPRESSION = {'': CompressionType.NONE, 'lz4': CompressionType.LZ4}
# room kept for finishing the file: this much plus twice the estimated summary [bytes]
RESERVE_BASE = 64 * 1024
# bytes of a message record besides its data (opcode, length, channel, sequence, 2 times),
# of its message index entry, and at most of a chunk's own fields and of each message
# index's header
_MESSAGE_RECORD = 31
_INDEX_ENTRY = 16
_CHUNK_RECORD = 128
_INDEX_HEADER = 15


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


class BagWriter:
    """Writes one MCAP bag. ``add_topic`` then ``write``; ``close`` (or ``with``) at the end.

    Times are nanoseconds since the epoch. Not thread-safe: call from one thread.
    """

    def __init__(self, path: str | os.PathLike | None = None, *, prefix: str = 'bag',
                 options: WriterOptions | None = None,
                 custom_data: dict[str, str] | None = None) -> None:
        self.options = options or WriterOptions()
        self.custom_data = dict(custom_data or {})
        self.path, file = create_bag_file(path, prefix=prefix)
        self._file = BagFile(file)
        self._mcap = Writer(self._file, chunk_size=self.options.chunk_size,
                            compression=_MCAP_COMPRESSION[self.options.compression],
                            enable_data_crcs=True)
        self._broken: BagError | None = None     # a write inside mcap failed (see the module)
        # messages not handed to mcap yet: (channel id, log time, data, publish time, sequence)
        self._pending: list[tuple[int, int, bytes, int, int]] = []
        self._pending_bytes = 0      # their records' size
        self._new_records = 0        # schemas and channels mcap holds for the next chunk
        self._summary_bytes = 0      # schema + channel records, for the reserve estimate
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, tuple[int, Topic]] = {}
        self._counts: dict[int, int] = {}       # flushed messages per channel id
        self._chunks = 0
        self._start_time: int | None = None
        self._end_time = 0
        self._last_flush = time.monotonic()
        self.failed: BagError | None = None
        self.lost = 0                # messages accepted but not written (disk full)
        self.closed = False
        self.complete = False        # True once close() wrote the summary
        try:
            self._guarded(lambda: self._mcap.start(profile=PROFILE, library=LIBRARY), 256)
        except BagError:        # not even the header fits: leave no empty file behind
            self.closed = True
            self._file.close(fsync=False)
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
        schema_id = self._schemas.get(topic.type)
        if schema_id is None:
            definition = definition or message_definition(topic.type)
            data = definition.text.encode('utf-8')
            schema_id = self._mcap.register_schema(topic.type, definition.encoding, data)
            self._schemas[topic.type] = schema_id
            size = len(data) + len(topic.type) + len(definition.encoding) + 32
            self._new_records += size
            self._summary_bytes += size
        metadata = {'offered_qos_profiles': dump_profiles(topic.offered_qos_profiles),
                    'topic_type_hash': topic.type_hash}
        channel_id = self._mcap.register_channel(topic.name, topic.serialization_format,
                                                 schema_id, metadata)
        self._topics[topic.name] = (channel_id, topic)
        self._counts[channel_id] = 0
        size = sum(map(len, metadata.values())) + len(topic.name) + 100
        self._new_records += size
        # the channel in the summary, and its topic in the rosbag2 metadata record
        self._summary_bytes += 2 * size + 500
        return channel_id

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
        if channel_id not in self._counts:
            raise ValueError(f'write: unknown channel id {channel_id}')
        publish_time = log_time if publish_time is None else publish_time
        if not (0 <= log_time < 2**64 and 0 <= publish_time < 2**64):
            raise ValueError(f'write: times must be nanoseconds in [0, 2**64), got '
                             f'{log_time}, {publish_time}')
        data = bytes(data)
        self._pending.append((channel_id, log_time, data, publish_time, sequence & 0xFFFFFFFF))
        self._pending_bytes += _MESSAGE_RECORD + len(data)
        self.maybe_flush()

    # --- flushing -------------------------------------------------------------------------

    def maybe_flush(self, now: float | None = None) -> bool:
        """Flush when the chunk is big, old or numerous enough; True if it flushed."""
        if self.closed or self.failed is not None or not self._pending:
            return False
        now = time.monotonic() if now is None else now
        o = self.options
        if (len(self._pending) >= o.flush_messages or self._pending_bytes >= o.chunk_size
                or now - self._last_flush >= o.flush_period):
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Write the waiting messages to the file now, as a chunk (with the schemas and
        channels added since: mcap puts them in the chunk of their first messages)."""
        self._check_open()
        self._last_flush = time.monotonic()
        if not self._pending:
            return
        messages, records = self._pending, self._pending_bytes + self._new_records
        self._pending, self._pending_bytes = [], 0
        chunks = 1 + records // self.options.chunk_size     # mcap closes chunks by size too
        try:
            self._guarded(lambda: self._write_chunks(messages),
                          self._room(records, len(messages), chunks))
        except BagError:
            self.lost += len(messages)
            raise
        self._new_records = 0
        self._chunks += chunks
        for channel_id, n in Counter(m[0] for m in messages).items():
            self._counts[channel_id] += n
        log_times = [m[1] for m in messages]
        self._end_time = max(self._end_time, max(log_times))
        start = min(log_times)
        self._start_time = start if self._start_time is None else min(self._start_time, start)

    def _write_chunks(self, messages: list[tuple[int, int, bytes, int, int]]) -> None:
        for message in messages:
            self._mcap.add_message(*message)
        self._mcap.flush()

    def _room(self, records: int, messages: int, chunks: int) -> int:
        """At most the bytes that a flush of ``records`` bytes of records (``messages``
        messages) in ``chunks`` chunks writes."""
        if self.options.compression == 'lz4':         # lz4's worst case, frame included
            records += records // 255 + 64 * chunks
        return (records + _INDEX_ENTRY * messages
                + chunks * (_CHUNK_RECORD + _INDEX_HEADER * len(self._topics)))

    def reserve_size(self) -> int:
        """Room to keep for the metadata record, DataEnd, summary and footer [bytes]."""
        chunk_index = 80 + 10 * len(self._topics)
        return RESERVE_BASE + 2 * (self._summary_bytes + chunk_index * (self._chunks + 1))

    def _guarded(self, action: Callable[[], None], size: int) -> None:
        """Have ``size`` bytes and the room to finish the file after them allocated, then
        run ``action`` (mcap writing ``size`` bytes at most). A full disk then fails before
        any byte, with mcap's state still the file's; a failure in ``action`` leaves the
        file cut back to the last complete flush (mcap's state no longer the file's)."""
        if self.failed is not None:
            raise self.failed
        try:
            self._file.reserve(size + self.reserve_size())
        except OSError as exc:
            raise self._fail(exc) from exc
        try:
            action()
        except OSError as exc:
            self._broken = self._fail(exc)
            raise self._broken from exc
        self._file.commit()

    def _fail(self, exc: OSError) -> BagError:
        if exc.errno in DISK_FULL:
            self.failed = DiskFullError(f'{self.path}: disk full ({exc.strerror}); kept '
                                        f'the {self.message_count} messages written before')
        else:
            self.failed = BagError(f'{self.path}: write failed ({exc.strerror or exc})')
        return self.failed

    # --- state ----------------------------------------------------------------------------

    @property
    def message_count(self) -> int:
        """Messages safely in the file (flushed)."""
        return sum(self._counts.values())

    @property
    def pending_count(self) -> int:
        """Messages accepted but not flushed yet."""
        return len(self._pending)

    def topic_counts(self) -> dict[str, int]:
        """Flushed messages per topic name."""
        return {name: self._counts[cid] for name, (cid, _) in self._topics.items()}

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
            topics=[(topic, self._counts[cid]) for cid, topic in self._topics.values()],
            custom_data=self.custom_data)

    # --- closing --------------------------------------------------------------------------

    def close(self) -> None:
        """Flush, write the metadata record, statistics and summary, and close the file.

        Safe to call twice. After a disk-full error (before or in this flush) it still
        finishes the file with what was written, and raises an error of this call after
        that; if even finishing fails, the file ends at the last complete chunk
        (``recover`` makes it whole) and the error is raised.
        """
        if self.closed:
            return
        error: BagError | None = None
        try:
            if self.failed is None:
                self.flush()
        except BagError as exc:
            error = exc
        self.closed = True
        self.lost += len(self._pending)
        self._pending = []
        try:
            if self._broken is not None:
                raise self._broken
            self._finish()
        except BagError as exc:
            error = error or exc
        finally:
            self._file.close(fsync=self.options.fsync_on_close and self.complete)
        if error is not None:
            raise error

    def _finish(self) -> None:
        """The metadata record, DataEnd, summary and footer, in the room kept for them."""
        self.failed = None
        self._file.release()
        metadata = {METADATA_KEY: serialized_metadata(self.summary())}
        try:
            self._mcap.add_metadata(METADATA_NAME, metadata)
            self._mcap.finish()
        except OSError as exc:
            raise self._fail(exc) from exc
        self.complete = True

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
