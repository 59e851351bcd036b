"""``masmpc view --web``: rerun's web viewer really served over HTTP (and its gRPC port), then stopped."""

import socket
import urllib.parse
import urllib.request

import pytest
from scenario_testlib import free_port, write_small_recording

from scenarios.view import serve_web


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return write_small_recording(tmp_path_factory.mktemp("run"))


def test_web_viewer_serves_the_page_and_stops(run_dir):
    port, grpc = free_port(), free_port()
    with serve_web(run_dir / "t.rrd", port=port, grpc_port=grpc, timeout=30.0) as server:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as resp:
            page = resp.read().decode()
            assert resp.status == 200
        assert "Rerun" in page and "<html" in page  # rerun's bundled web viewer, not some other server
        # the gRPC server holding the recording listens too
        with socket.create_connection(("127.0.0.1", grpc), timeout=5):
            pass
        assert server.process.poll() is None
    # stopped: the process is gone and the port is free again
    assert server.process.poll() is not None
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))
