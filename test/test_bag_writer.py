"""ul_inverse.bag.writer / reader: bags that rosbag2, Foxglove, mcap and rosbags read."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from ul_inverse.bag import (BagError, BagExistsError, BagFormatError, BagReader, BagWriter,
                            DiskFullError, QosProfile, Topic, WriterOptions)
from ul_inverse.bag.cdr import encode_joint_state
from ul_inverse.bag.qos import parse_profiles
from ul_inverse.bag.recover import recover
from ul_inverse.bag.schemas import message_definition, type_hash

JOINT_STATE = 'sensor_msgs/msg/JointState'
T0 = 1_700_000_000_000_000_000
MS = 1_000_000


def joint_state(i: int) -> bytes:
    return encode_joint_state(T0 + i * MS, ['a', 'b'], [float(i), -float(i)])


def write_bag(path: Path, n: int = 50, topics: tuple[str, ...] = ('/control', '/joint_states'),
              **options) -> BagWriter:
    messages = [joint_state(i) for i in range(n)]
    writer = BagWriter(path, options=WriterOptions(**options) if options else None)
    ids = [writer.add_topic(Topic(t, JOINT_STATE, (QosProfile(),), type_hash(JOINT_STATE)))
           for t in topics]
    for i, data in enumerate(messages):
        for cid in ids:
            writer.write(cid, data, T0 + i * MS)
    writer.close()
    return writer


def mcap_messages(path: Path) -> list:
    with open(path, 'rb') as f:
        return list(make_reader(f, validate_crcs=True).iter_messages(log_time_order=True))


def test_a_closed_bag_is_read_by_mcap_with_crcs_and_its_counts_match(tmp_path):
    write_bag(tmp_path / 'a.mcap', n=40)
    messages = mcap_messages(tmp_path / 'a.mcap')
    assert len(messages) == 80
    assert [m.data for _, c, m in messages if c.topic == '/control'] == [
        joint_state(i) for i in range(40)]


def test_a_closed_bag_validates_record_by_record_with_data_and_summary_crcs(tmp_path):
    write_bag(tmp_path / 'a.mcap', n=10)
    with open(tmp_path / 'a.mcap', 'rb') as f:
        records = list(StreamReader(f, validate_crcs=True).records)
    names = [type(r).__name__ for r in records]
    assert names[0] == 'Header' and names[-1] == 'Footer'
    assert records[0].profile == 'ros2'
    assert 'DataEnd' in names and 'Statistics' in names and 'MetadataIndex' in names
    assert records[names.index('DataEnd')].data_section_crc != 0
    assert records[-1].summary_crc != 0


def test_a_closed_bag_is_read_by_rosbags_with_types_and_qos(tmp_path):
    from rosbags.highlevel import AnyReader
    write_bag(tmp_path / 'a.mcap', n=30)
    with AnyReader([tmp_path / 'a.mcap']) as reader:
        assert reader.message_count == 60
        conns = {c.topic: c for c in reader.connections}
        assert set(conns) == {'/control', '/joint_states'}
        assert conns['/control'].msgtype == JOINT_STATE
        qos = conns['/control'].ext.offered_qos_profiles[0]
        assert (qos.reliability.name, qos.durability.name, qos.depth) == ('RELIABLE', 'VOLATILE', 10)
        decoded = [reader.deserialize(raw, c.msgtype) for c, _, raw in
                   reader.messages(connections=[conns['/control']])]
    assert [m.position[0] for m in decoded] == [float(i) for i in range(30)]


def test_schemas_are_full_ros2msg_text_and_channels_carry_qos_and_type_hash(tmp_path):
    write_bag(tmp_path / 'a.mcap', n=1)
    with open(tmp_path / 'a.mcap', 'rb') as f:
        summary = make_reader(f).get_summary()
    (schema,) = summary.schemas.values()
    assert (schema.name, schema.encoding) == (JOINT_STATE, 'ros2msg')
    assert schema.data.decode() == message_definition(JOINT_STATE).text
    for channel in summary.channels.values():
        assert channel.message_encoding == 'cdr'
        assert parse_profiles(channel.metadata['offered_qos_profiles']) == (QosProfile(),)
        assert channel.metadata['topic_type_hash'].startswith('RIHS01_')


def test_the_rosbag2_metadata_record_states_version_9_counts_and_topics(tmp_path):
    write_bag(tmp_path / 'a.mcap', n=5)
    with BagReader(tmp_path / 'a.mcap') as reader:
        meta = reader.rosbag2_metadata()
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['message_count'] == 10
    assert meta['starting_time']['nanoseconds_since_epoch'] == T0
    assert meta['duration']['nanoseconds'] == 4 * MS
    assert meta['relative_file_paths'] == ['a.mcap']
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert topics['/control']['message_count'] == 5
    qos = topics['/control']['topic_metadata']['offered_qos_profiles'][0]
    assert qos['history'] == 'keep_last' and qos['reliability'] == 'reliable'


def test_statistics_count_every_message_per_channel(tmp_path):
    write_bag(tmp_path / 'a.mcap', n=700)
    with BagReader(tmp_path / 'a.mcap') as reader:
        assert reader.message_count == 1400
        assert reader.topic_counts == {'/control': 700, '/joint_states': 700}
        assert (reader.start_time, reader.end_time) == (T0, T0 + 699 * MS)


def test_an_existing_bag_is_never_overwritten(tmp_path):
    write_bag(tmp_path / 'a.mcap', n=3)
    before = (tmp_path / 'a.mcap').read_bytes()
    with pytest.raises(BagExistsError, match='already exists'):
        BagWriter(tmp_path / 'a.mcap')
    assert (tmp_path / 'a.mcap').read_bytes() == before


def test_default_names_in_one_second_are_all_different(tmp_path, monkeypatch):
    monkeypatch.setenv('UL_INVERSE_BAGS', str(tmp_path / 'bags'))
    writers = [BagWriter(prefix='run') for _ in range(3)]
    for w in writers:
        w.close()
    paths = {w.path for w in writers}
    assert len(paths) == 3
    assert all(p.parent == tmp_path / 'bags' and p.name.startswith('run-') for p in paths)


def test_a_folder_as_output_gets_a_new_bag_inside(tmp_path):
    writer = BagWriter(tmp_path, prefix='x')
    writer.close()
    assert writer.path.parent == tmp_path and writer.path.suffix == '.mcap'


def test_close_twice_is_harmless(tmp_path):
    writer = write_bag(tmp_path / 'a.mcap', n=2)
    size = (tmp_path / 'a.mcap').stat().st_size
    writer.close()
    assert (tmp_path / 'a.mcap').stat().st_size == size
    assert writer.complete


def test_writing_after_close_is_an_error(tmp_path):
    writer = write_bag(tmp_path / 'a.mcap', n=1)
    with pytest.raises(BagError, match='closed'):
        writer.write(1, joint_state(0), T0)


def test_a_topic_added_again_with_another_type_is_refused(tmp_path):
    with BagWriter(tmp_path / 'a.mcap') as writer:
        writer.add_topic(Topic('/x', JOINT_STATE))
        assert writer.add_topic(Topic('/x', JOINT_STATE)) == 1
        with pytest.raises(ValueError, match='already recorded as sensor_msgs/msg/JointState'):
            writer.add_topic(Topic('/x', 'std_msgs/msg/String'))


def test_unknown_compression_is_refused():
    with pytest.raises(ValueError, match="compression must be one of"):
        WriterOptions(compression='bz2')


def test_lz4_chunks_are_read_back(tmp_path):
    write_bag(tmp_path / 'a.mcap', n=20, compression='lz4')
    assert len(mcap_messages(tmp_path / 'a.mcap')) == 40


def test_flushed_messages_are_on_disk_while_the_writer_is_still_open(tmp_path):
    """What a SIGKILL would leave: everything flushed is recoverable from a copy."""
    messages = [joint_state(i) for i in range(110)]
    writer = BagWriter(tmp_path / 'open.mcap',          # flushes by count only here
                       options=WriterOptions(flush_messages=25, flush_period=1e9))
    cid = writer.add_topic(Topic('/control', JOINT_STATE))
    for i, data in enumerate(messages):
        writer.write(cid, data, T0 + i * MS)
    assert (writer.message_count, writer.pending_count) == (100, 10)
    shutil.copy(tmp_path / 'open.mcap', tmp_path / 'killed.mcap')
    writer.close()
    result = recover(tmp_path / 'killed.mcap', tmp_path / 'fixed.mcap')
    assert result.messages == 100
    assert [m.data for _, _, m in mcap_messages(tmp_path / 'fixed.mcap')] == [
        joint_state(i) for i in range(100)]


def test_a_chunk_older_than_the_flush_period_is_written_out(tmp_path):
    """On the writer's own clock argument, not a sleep: the period is an hour, so nothing
    flushes by itself however slow the machine, and ``now`` is an hour on or not."""
    import time
    before = time.monotonic()
    writer = BagWriter(tmp_path / 'a.mcap', options=WriterOptions(flush_period=3600.0))
    cid = writer.add_topic(Topic('/control', JOINT_STATE))
    writer.write(cid, joint_state(0), T0)
    assert writer.pending_count == 1
    assert not writer.maybe_flush(now=before + 3599.0)      # younger than the period
    assert writer.pending_count == 1 and writer.message_count == 0
    assert writer.maybe_flush(now=time.monotonic() + 3600.0)
    assert writer.pending_count == 0 and writer.message_count == 1
    writer.close()


def test_reading_a_bag_without_summary_names_recover(tmp_path):
    writer = BagWriter(tmp_path / 'open.mcap', options=WriterOptions(flush_messages=1))
    cid = writer.add_topic(Topic('/control', JOINT_STATE))
    writer.write(cid, joint_state(0), T0)
    shutil.copy(tmp_path / 'open.mcap', tmp_path / 'killed.mcap')
    writer.close()
    with pytest.raises(BagFormatError, match='ul-inverse recover'):
        BagReader(tmp_path / 'killed.mcap')


# --- full disk (small_disk: conftest.py, a tmpfs and a file size limit) ------------------

def test_a_full_disk_raises_once_and_keeps_what_was_written(small_disk):
    bag = small_disk.path / 'full.mcap'
    with small_disk.applied():
        writer = BagWriter(bag, options=WriterOptions(flush_messages=5))
        cid = writer.add_topic(Topic('/control', JOINT_STATE))
        big = encode_joint_state(T0, ['a'], [1.0] * 1000)      # about 8 KB
        written = 0
        with pytest.raises(DiskFullError, match='disk full'):
            for i in range(1000):
                writer.write(cid, big, T0 + i * MS)
                written += 1
        kept = writer.message_count
        writer.close()      # the space kept in reserve is enough to finish the file
    assert 0 < kept <= written < 1000
    assert writer.complete
    assert len(mcap_messages(bag)) == kept
    with BagReader(bag) as reader:
        assert reader.message_count == kept


def test_a_full_disk_in_the_last_flush_still_finishes_the_bag(small_disk):
    bag = small_disk.path / 'full.mcap'
    with small_disk.applied():
        writer = BagWriter(bag,        # nothing flushed before close
                           options=WriterOptions(flush_messages=10**9, flush_period=1e9,
                                                 chunk_size=10**9))
        cid = writer.add_topic(Topic('/control', JOINT_STATE))
        big = encode_joint_state(T0, ['a'], [1.0] * 1000)
        for i in range(40):                                 # about 320 KB: more than the disk
            writer.write(cid, big, T0 + i * MS)
        with pytest.raises(DiskFullError, match='kept the 0 messages'):
            writer.close()
    assert writer.complete and writer.lost == 40
    with BagReader(bag) as reader:
        assert reader.message_count == 0 and set(reader.topics) == {'/control'}


def test_without_room_kept_a_full_disk_leaves_the_complete_chunks_for_recover(
        small_disk, monkeypatch, tmp_path):
    """Where fallocate is missing: on a full disk the file ends at the last complete chunk;
    under a file size limit, known before any write, the room is kept below it all the same
    and the bag is finished."""
    import ul_inverse.bag.bagfile as bagfile
    monkeypatch.setattr(bagfile, '_fallocate', lambda: None)
    bag = small_disk.path / 'full.mcap'
    with small_disk.applied():
        writer = BagWriter(bag, options=WriterOptions(flush_messages=5))
        cid = writer.add_topic(Topic('/control', JOINT_STATE))
        big = encode_joint_state(T0, ['a'], [1.0] * 1000)
        with pytest.raises(DiskFullError, match='disk full'):
            for i in range(1000):
                writer.write(cid, big, T0 + i * MS)
        kept = writer.message_count
        if small_disk.kind == 'file_size_limit':
            writer.close()
        else:
            with pytest.raises(DiskFullError):
                writer.close()
    assert kept > 0
    if small_disk.kind == 'file_size_limit':
        assert writer.complete and len(mcap_messages(bag)) == kept
        return
    assert not writer.complete
    result = recover(bag, tmp_path / 'fixed.mcap')
    assert result.messages == kept and result.read_bytes == result.source_bytes
    assert 'no summary' in result.stopped


def test_a_finished_bag_keeps_no_space_reserved(tmp_path):
    write_bag(tmp_path / 'a.mcap', n=3)
    st = os.stat(tmp_path / 'a.mcap')
    assert st.st_blocks * 512 < st.st_size + 64 * 1024


def test_chunk_and_message_indexes_point_at_the_records_they_name(tmp_path):
    """What rosbag2's C++ reader uses to read in time order without scanning."""
    import io
    import struct
    from mcap.data_stream import ReadDataStream
    from mcap.records import Message, MessageIndex
    write_bag(tmp_path / 'a.mcap', n=400, flush_messages=100, flush_period=1e9)
    data = (tmp_path / 'a.mcap').read_bytes()
    with open(tmp_path / 'a.mcap', 'rb') as f:
        chunk_indexes = make_reader(f).get_summary().chunk_indexes
    assert len(chunk_indexes) == 8
    for ci in chunk_indexes:
        opcode, length = struct.unpack_from('<BQ', data, ci.chunk_start_offset)
        assert (opcode, 9 + length) == (0x06, ci.chunk_length)
        records_start = ci.chunk_start_offset + 9 + 8 * 3 + 4 + 4 + 8   # no compression
        for channel_id, offset in ci.message_index_offsets.items():
            opcode, length = struct.unpack_from('<BQ', data, offset)
            assert opcode == 0x07
            index = MessageIndex.read(ReadDataStream(io.BytesIO(data[offset + 9:offset + 9 + length])))
            for log_time, rel in index.records:
                opcode, length = struct.unpack_from('<BQ', data, records_start + rel)
                start = records_start + rel + 9
                message = Message.read(ReadDataStream(io.BytesIO(data[start:start + length])), length)
                assert opcode == 0x05
                assert (message.channel_id, message.log_time) == (channel_id, log_time)


def test_a_disk_too_full_for_the_header_leaves_no_file(small_disk):
    with small_disk.applied():
        small_disk.fill()
        with pytest.raises(DiskFullError, match='disk full'):
            BagWriter(small_disk.path / 'x.mcap')
    assert not (small_disk.path / 'x.mcap').exists()
