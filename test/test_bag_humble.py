"""The bags we write open in Humble's and Iron's rosbag2.

``_humble_reads`` transcribes what rosbag2's humble branch decodes from ``metadata.yaml``
(``rosbag2_storage/src/rosbag2_storage/metadata_io.cpp``: each key it reads with ``as<T>()``,
which throws when the key is missing or of another kind) and what its sqlite3 plug-in selects
(``sqlite_storage.cpp``); Iron's decoder adds ``custom_data`` (a map) and
``type_description_hash`` (a string) from version 6 and 7 on.
"""

import sqlite3
from dataclasses import replace

import numpy as np
import pytest
import yaml
from rosbags.interfaces import QosDurability
from rosbags.rosbag2 import Reader

from lidartune_ros.config.schema import DEFAULT_BAG_VERSION
from lidartune_ros.data.bag import read_sequence
from lidartune_ros.data.bag_writer import static_transform, write_sequence
from lidartune_ros.data.ground_truth import GroundTruthSource

from conftest import cli

HUMBLE_QOS_KEYS = {'history': int, 'depth': int, 'reliability': int, 'durability': int,
                   'deadline': dict, 'lifespan': dict, 'liveliness': int,
                   'liveliness_lease_duration': dict, 'avoid_ros_namespace_conventions': bool}


def _humble_reads(bag) -> dict:
    """``metadata.yaml`` as Humble's and Iron's decoders read it; AssertionError: they throw."""
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    version = info['version']
    assert isinstance(version, int) and version <= 8, 'Humble reads offered_qos_profiles as ' \
        'a string, which version 9 writes as a list'
    assert isinstance(info['storage_identifier'], str)
    for key in ('duration', 'starting_time', 'message_count', 'relative_file_paths',
                'compression_format', 'compression_mode', 'files'):
        assert key in info, key
    assert isinstance(info['duration']['nanoseconds'], int)
    assert isinstance(info['starting_time']['nanoseconds_since_epoch'], int)
    for f in info['files']:
        assert isinstance(f['path'], str) and isinstance(f['message_count'], int)
        assert isinstance(f['duration']['nanoseconds'], int)
        assert isinstance(f['starting_time']['nanoseconds_since_epoch'], int)
    assert info['custom_data'] is None or isinstance(info['custom_data'], dict)  # Iron, v6+
    for topic in info['topics_with_message_count']:
        assert isinstance(topic['message_count'], int)
        meta = topic['topic_metadata']
        for key in ('name', 'type', 'serialization_format', 'offered_qos_profiles',
                    'type_description_hash'):  # the hash: Iron, v7+
            assert isinstance(meta[key], str), (meta['name'], key)
        for qos in yaml.safe_load(meta['offered_qos_profiles']) or []:  # rosbag2_transport
            assert {k: type(qos[k]) for k in HUMBLE_QOS_KEYS} == HUMBLE_QOS_KEYS, qos
            for k in ('deadline', 'lifespan', 'liveliness_lease_duration'):
                assert set(qos[k]) == {'sec', 'nsec'}
    return info


def _sqlite_topics(bag) -> list[tuple]:
    """What Humble's sqlite3 plug-in selects from a bag's topics table."""
    with sqlite3.connect(next(bag.glob('*.db3'))) as db:
        return db.execute('SELECT name, type, serialization_format, offered_qos_profiles '
                          'FROM topics ORDER BY id').fetchall()


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_simulate_writes_a_bag_humble_reads(tmp_path, storage):
    bag = tmp_path / 'sim'
    cli('simulate', str(bag), '--frames', '2', '--imu-rate', '50', '--storage', storage,
        check=True)
    info = _humble_reads(bag)
    assert info['version'] == DEFAULT_BAG_VERSION == 8
    assert info['storage_identifier'] == storage
    topics = {t['topic_metadata']['name'] for t in info['topics_with_message_count']}
    assert topics == {'/points', '/ground_truth', '/imu', '/tf_static'}
    if storage == 'sqlite3':
        assert {row[0] for row in _sqlite_topics(bag)} == topics
    assert len(read_sequence(bag).clouds) == 2


def test_bag_version_9_on_request_and_both_read_back_alike(tmp_path, small_seq):
    v8 = write_sequence(tmp_path / 'v8', small_seq)
    v9 = write_sequence(tmp_path / 'v9', small_seq, version=9)
    assert yaml.safe_load((v9 / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']['version'] == 9
    with pytest.raises(AssertionError, match='version 9'):
        _humble_reads(v9)
    a, b = read_sequence(v8), read_sequence(v9)
    assert np.array_equal(a.stamps_ns, b.stamps_ns)
    assert all(np.array_equal(x, y) for x, y in zip(a.clouds, b.clouds))


def test_bag_version_flag_is_checked(tmp_path):
    proc = cli('simulate', str(tmp_path / 'x'), '--frames', '2', '--bag-version', '5')
    assert proc.returncode == 2 and 'invalid choice' in proc.stderr
    assert not (tmp_path / 'x').exists()


def test_tf_static_is_transient_local_and_carried_topics_keep_their_qos(tmp_path, small_seq):
    mount = np.eye(4)
    mount[:3, 3] = (0.1, 0.0, 0.3)
    tf = static_transform('base_link', 'velodyne', mount, int(small_seq.stamps_ns[0]))
    seq = replace(small_seq, carried=(tf,))
    src = write_sequence(tmp_path / 'src', seq)
    copy = write_sequence(tmp_path / 'copy', replace(seq, carried=()), carry_from=src)
    for bag in (src, copy):
        _humble_reads(bag)
        with Reader(bag) as reader:
            qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        assert [q.durability for q in qos['/tf_static']] == [QosDurability.TRANSIENT_LOCAL]
        assert qos['/points'] == []
    gt = read_sequence(copy, ground_truth=GroundTruthSource(topic='/ground_truth')).gt
    assert gt is not None and len(gt.poses) == len(seq)
