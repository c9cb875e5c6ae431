"""Reading a finished bag: topics (with type, QoS, hash, schema) and raw messages.

Uses the ``mcap`` reader with CRC validation. A file without a summary (its writer was
killed) raises ``BagFormatError`` naming ``ul-inverse recover``.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterable, Iterator

import yaml

from .errors import BagError, BagFormatError
from .metadata import METADATA_KEY, METADATA_NAME, Topic
from .qos import parse_profiles
from .schemas import MessageDefinition


@dataclass(frozen=True)
class BagMessage:
    """One message as stored: CDR bytes, times in nanoseconds since the epoch."""
    topic: str
    type: str
    log_time: int
    publish_time: int
    data: bytes


def topic_from_channel(channel, schema) -> Topic:
    """The :class:`Topic` of an mcap ``Channel`` and its ``Schema`` (None for none)."""
    meta = channel.metadata or {}
    try:
        profiles = parse_profiles(meta.get('offered_qos_profiles', ''))
    except ValueError:
        profiles = ()
    return Topic(name=channel.topic, type=schema.name if schema else '',
                 offered_qos_profiles=profiles, type_hash=meta.get('topic_type_hash', ''),
                 serialization_format=channel.message_encoding)


def _ends_with_magic(f) -> bool:
    from mcap.writer import MCAP0_MAGIC as MAGIC
    f.seek(0, os.SEEK_END)
    if f.tell() < 2 * len(MAGIC):
        f.seek(0)
        return False
    f.seek(-len(MAGIC), os.SEEK_END)
    tail = f.read(len(MAGIC))
    f.seek(0)
    return tail == MAGIC


class BagReader:
    """An open bag; use as a context manager or call :meth:`close`."""

    def __init__(self, path: str | os.PathLike) -> None:
        from mcap.exceptions import McapError
        from mcap.reader import make_reader
        self.path = os.fspath(path)
        try:
            self._file = open(self.path, 'rb')
        except OSError as exc:
            raise BagError(f'{self.path}: cannot open ({exc.strerror or exc})') from exc
        if not _ends_with_magic(self._file):
            self._file.close()
            raise BagFormatError(f'{self.path}: the bag is not finished (no summary: was its '
                                 f'writer killed?); run: ul-inverse recover {self.path}')
        try:
            self._reader = make_reader(self._file, validate_crcs=True)
            summary = self._reader.get_summary()
        except (McapError, ValueError, EOFError, OSError) as exc:
            self._file.close()
            raise BagFormatError(f'{self.path}: not a complete MCAP bag ({exc}); '
                                 'if its writer was killed, run: ul-inverse recover '
                                 f'{self.path}') from exc
        if summary is None:
            self._file.close()
            raise BagFormatError(f'{self.path}: the bag has no summary (its writer was '
                                 f'killed?); run: ul-inverse recover {self.path}')
        self._summary = summary
        self.topics: dict[str, Topic] = {}
        self.definitions: dict[str, MessageDefinition] = {}
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            self.topics[channel.topic] = topic_from_channel(channel, schema)
            if schema is not None:
                self.definitions[schema.name] = MessageDefinition(
                    schema.name, schema.encoding, schema.data.decode('utf-8', 'replace'))
        stats = summary.statistics
        self.message_count = stats.message_count if stats else 0
        self.start_time = stats.message_start_time if stats else 0
        self.end_time = stats.message_end_time if stats else 0
        self.topic_counts = {summary.channels[cid].topic: n
                             for cid, n in (stats.channel_message_counts.items() if stats else ())
                             if cid in summary.channels}

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order, only of ``topics`` when given."""
        from mcap.exceptions import McapError
        wanted = list(topics) if topics is not None else None
        try:
            for schema, channel, message in self._reader.iter_messages(
                    topics=wanted, log_time_order=True):
                yield BagMessage(channel.topic, schema.name if schema else '',
                                 message.log_time, message.publish_time, message.data)
        except (McapError, ValueError) as exc:
            raise BagFormatError(f'{self.path}: unreadable data ({exc})') from exc

    def rosbag2_metadata(self) -> dict | None:
        """The parsed ``serialized_metadata`` of the (last) ``rosbag2`` record, if any."""
        found = None
        for record in self._reader.iter_metadata():
            if record.name == METADATA_NAME and METADATA_KEY in record.metadata:
                found = record.metadata[METADATA_KEY]
        return yaml.safe_load(found) if found is not None else None

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> 'BagReader':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
