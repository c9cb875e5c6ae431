"""ul_inverse.bag.recover: a killed writer's file becomes a complete bag again."""
from __future__ import annotations

import os
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

from ul_inverse.bag import BagExistsError, BagFormatError, BagReader, BagWriter, QosProfile, Topic
from ul_inverse.bag.cdr import encode_joint_state
from ul_inverse.bag.recover import main, recover
from ul_inverse.bag.writer import WriterOptions

JOINT_STATE = 'sensor_msgs/msg/JointState'
T0 = 1_700_000_000_000_000_000
MS = 1_000_000
PER_CHUNK = 10


def message(i: int) -> bytes:
    return encode_joint_state(T0 + i * MS, ['a'], [float(i)])


def killed_bag(tmp_path: Path, chunks: int = 5, compression: str = '') -> tuple[Path, list[int]]:
    """A bag as a SIGKILL leaves it after ``chunks`` flushes (plus a pending half chunk);
    also the file size after each flush."""
    path = tmp_path / 'open.mcap'
    messages = [message(i) for i in range(chunks * PER_CHUNK + PER_CHUNK // 2)]
    writer = BagWriter(path, options=WriterOptions(flush_messages=PER_CHUNK, flush_period=1e9,
                                                   compression=compression))
    cid = writer.add_topic(Topic('/control', JOINT_STATE,
                                 (QosProfile(durability='transient_local'),), 'RIHS01_x'))
    sizes = []
    for i, data in enumerate(messages):
        writer.write(cid, data, T0 + i * MS)
        if (i + 1) % PER_CHUNK == 0:
            sizes.append(os.path.getsize(path))
    killed = tmp_path / 'killed.mcap'
    killed.write_bytes(path.read_bytes())
    writer.close()
    return killed, sizes


def cut(path: Path, size: int) -> Path:
    out = path.with_name(f'cut-{size}.mcap')
    out.write_bytes(path.read_bytes()[:size])
    return out


def indices(path: Path) -> list[int]:
    """The message numbers in ``path``, read with mcap (CRCs checked) and rclpy."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    with open(path, 'rb') as f:
        return [int(deserialize_message(m.data, JointState).position[0])
                for _, _, m in make_reader(f, validate_crcs=True).iter_messages()]


def test_a_killed_bag_gets_back_every_flushed_message(tmp_path):
    killed, sizes = killed_bag(tmp_path)
    result = recover(killed, tmp_path / 'fixed.mcap')
    assert result.messages == 5 * PER_CHUNK
    assert indices(result.output) == list(range(5 * PER_CHUNK))
    assert result.read_bytes == sizes[-1] == result.source_bytes


def test_a_killed_lz4_bag_gets_back_every_flushed_message(tmp_path):
    killed, sizes = killed_bag(tmp_path, compression='lz4')
    result = recover(cut(killed, sizes[3] + 20), tmp_path / 'fixed.mcap')
    assert indices(result.output) == list(range(4 * PER_CHUNK))
    assert result.chunks == 4 and 'cut off' in result.stopped


def test_a_chunk_cut_in_the_middle_is_left_out_and_the_ones_before_kept(tmp_path):
    killed, sizes = killed_bag(tmp_path)
    result = recover(cut(killed, sizes[2] + (sizes[3] - sizes[2]) // 2), tmp_path / 'f.mcap')
    assert indices(result.output) == list(range(3 * PER_CHUNK))
    assert 'cut off' in result.stopped


def test_a_record_header_cut_off_stops_cleanly(tmp_path):
    killed, sizes = killed_bag(tmp_path)
    result = recover(cut(killed, sizes[1] + 4), tmp_path / 'f.mcap')
    assert indices(result.output) == list(range(2 * PER_CHUNK))
    assert 'header cut off' in result.stopped


def test_a_damaged_chunk_stops_the_recovery_before_it(tmp_path):
    killed, sizes = killed_bag(tmp_path)
    data = bytearray(killed.read_bytes())
    data[sizes[3] - 200] ^= 0xFF          # inside the 4th chunk's messages
    damaged = tmp_path / 'damaged.mcap'
    damaged.write_bytes(bytes(data))
    result = recover(damaged, tmp_path / 'f.mcap')
    assert indices(result.output) == list(range(3 * PER_CHUNK))
    assert 'damaged' in result.stopped


def test_a_complete_bag_is_copied_whole(tmp_path):
    killed, _ = killed_bag(tmp_path)
    complete = tmp_path / 'open.mcap'
    result = recover(complete, tmp_path / 'copy.mcap')
    assert result.complete_source
    assert indices(result.output) == list(range(5 * PER_CHUNK + PER_CHUNK // 2))


def test_the_recovered_bag_keeps_types_qos_and_hashes_and_has_a_summary(tmp_path):
    from rosbags.highlevel import AnyReader
    killed, _ = killed_bag(tmp_path)
    result = recover(killed, tmp_path / 'fixed.mcap')
    with BagReader(result.output) as reader:
        topic = reader.topics['/control']
        assert topic.type == JOINT_STATE and topic.type_hash == 'RIHS01_x'
        assert topic.offered_qos_profiles == (QosProfile(durability='transient_local'),)
        assert reader.rosbag2_metadata()['message_count'] == 5 * PER_CHUNK
    with AnyReader([result.output]) as reader:
        assert reader.message_count == 5 * PER_CHUNK


def test_a_bag_of_another_writer_with_zstd_chunks_is_read_too(tmp_path):
    """rosbags writes rosbag2's storage-compressed MCAP (zstd chunks); mcap's reader needs
    zstandard for those, recover takes backports.zstd where that is missing."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    from ul_inverse.bag.cdr import typestore
    writer = Writer(tmp_path / 'other', version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        conn = writer.add_connection('/control', JOINT_STATE, typestore=typestore())
        for i in range(20):
            writer.write(conn, T0 + i * MS, message(i))
    source = tmp_path / 'other' / 'other.mcap'
    with open(source, 'rb') as f:
        assert {r.compression for r in StreamReader(f, emit_chunks=True).records
                if isinstance(r, Chunk)} == {'zstd'}
    result = recover(source, tmp_path / 'fixed.mcap')
    assert result.complete_source and result.chunks >= 1
    assert indices(result.output) == list(range(20))


def test_recover_never_overwrites(tmp_path):
    killed, _ = killed_bag(tmp_path)
    (tmp_path / 'taken.mcap').write_bytes(b'keep')
    with pytest.raises(BagExistsError, match='already exists'):
        recover(killed, tmp_path / 'taken.mcap')
    assert (tmp_path / 'taken.mcap').read_bytes() == b'keep'


def test_default_outputs_are_new_names_beside_the_source(tmp_path):
    killed, _ = killed_bag(tmp_path)
    first = recover(killed).output
    second = recover(killed).output
    assert (first.name, second.name) == ('killed.recovered.mcap', 'killed.recovered-1.mcap')


def test_a_file_that_is_not_mcap_is_refused(tmp_path):
    (tmp_path / 'x.mcap').write_bytes(b'not a bag at all')
    with pytest.raises(BagFormatError, match='not an MCAP file'):
        recover(tmp_path / 'x.mcap', tmp_path / 'y.mcap')
    assert not (tmp_path / 'y.mcap').exists()


def test_the_command_prints_the_output_and_what_it_read(tmp_path, capsys):
    killed, _ = killed_bag(tmp_path)
    assert main([str(killed), '-o', str(tmp_path / 'fixed.mcap')]) == 0
    out, err = capsys.readouterr()
    assert out.strip() == str(tmp_path / 'fixed.mcap')
    assert f'{5 * PER_CHUNK} messages on 1 topics' in err and len(err.strip().splitlines()) == 1


def test_the_command_reports_a_missing_file_in_one_line(tmp_path, capsys):
    assert main([str(tmp_path / 'nope.mcap')]) == 1
    err = capsys.readouterr().err
    assert 'cannot open' in err and len(err.strip().splitlines()) == 1
