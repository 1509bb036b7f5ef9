"""The learner node as a process, with a client of its services, for the tests of this folder."""

import pytest


@pytest.fixture
def learner(cell_client, processes, tmp_path):
    proc = processes.start('wam_dmp_node', 'learner', ros_args=('-p', f'output_dir:={tmp_path / "episodes"}'))
    client = cell_client(('learn', 'cancel', 'status'))
    assert client.wait_answering(client.clients, 30.0), processes.log(proc)
    yield client
    assert proc.poll() is None, f'the learner died:\n{processes.log(proc)}'
