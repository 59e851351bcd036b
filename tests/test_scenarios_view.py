"""``masmpc view OUT_DIR [--web]``: the recording found, the viewer command line, the refusals (the web viewer
really served over HTTP is in ``tests/acceptance/test_web_viewer.py``)."""

import json
import socket
import urllib.parse
import urllib.request

import pytest
from scenario_testlib import free_port, write_small_recording

from scenarios import ScenarioError
from scenarios.cli import main
from scenarios.view import find_recording, find_rerun, serve_web, view, viewer_command


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return write_small_recording(tmp_path_factory.mktemp("run"))


def test_native_command_is_rerun_on_the_file(run_dir):
    cmd = view(run_dir, argv_only=True)
    assert cmd.recording == run_dir / "t.rrd" and cmd.url is None
    assert cmd.argv == (str(find_rerun()), str(run_dir / "t.rrd"))
    assert find_rerun().name == "rerun"  # the viewer of the rerun-sdk in this environment


def test_web_command_and_address(run_dir):
    cmd = viewer_command(run_dir / "t.rrd", web=True, port=9191, grpc_port=9877)
    assert cmd.argv[1:] == (str(run_dir / "t.rrd"), "--serve-web", "--web-viewer-port", "9191", "--port", "9877",
                            "--bind", "127.0.0.1")
    url = urllib.parse.urlsplit(cmd.url)
    assert (url.scheme, url.netloc) == ("http", "localhost:9191")
    # the page is told where the gRPC server holding the recording is
    assert urllib.parse.parse_qs(url.query)["url"] == ["rerun+http://localhost:9877/proxy"]
    other = viewer_command(run_dir / "t.rrd", web=True, bind="0.0.0.0", host="tower-ws")
    assert other.url.startswith("http://tower-ws:9090/?url=rerun%2Bhttp%3A%2F%2Ftower-ws%3A9876%2Fproxy")


def test_the_recording_the_manifest_lists_is_taken(tmp_path, run_dir):
    for name in ("a.rrd", "b.rrd"):
        (tmp_path / name).write_bytes((run_dir / "t.rrd").read_bytes())
    with pytest.raises(ScenarioError, match=r"several recordings \(a.rrd, b.rrd\) and no manifest"):
        find_recording(tmp_path)
    manifest = {"format": "masmpc-run/1", "status": "complete", "scenario": "t", "scenario_file": None,
                "scenario_sha256": "0" * 64, "scenario_hashed": "table", "seed": 0, "package_version": "0.1.0",
                "started": "2026-12-15T00:00:00+00:00", "ended": "2026-12-15T00:00:01+00:00",
                "files": [{"name": "b.rrd", "size": 1}], "pid": 1}
    (tmp_path / "run.json").write_text(json.dumps(manifest))
    assert find_recording(tmp_path) == tmp_path / "b.rrd"


@pytest.mark.parametrize("what, kwargs, match", [
    ("port", {"port": 0}, r"port: expected a TCP port 1..65535, got 0"),
    ("grpc_port", {"grpc_port": 70000}, r"grpc_port: expected a TCP port 1..65535, got 70000"),
    ("same", {"port": 9000, "grpc_port": 9000}, r"port, grpc_port: .* two ports, got 9000 for both"),
    ("bind", {"bind": "a b"}, r"bind: expected an IP address .* got 'a b'"),
    ("rerun", {"rerun": "/no/such/rerun"}, r"rerun: expected the rerun viewer executable, got '/no/such/rerun'"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_bad_options_are_refused(run_dir, what, kwargs, match):
    with pytest.raises(ScenarioError, match=match):
        viewer_command(run_dir / "t.rrd", web=True, **kwargs)


def test_cli_refusals_exit_2_with_one_line(tmp_path, run_dir, capsys, monkeypatch):
    assert main(["view", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("masmpc view: error: OUT_DIR") and "no rerun recording (*.rrd)" in err
    assert err.count("\n") == 1
    assert main(["view", str(tmp_path / "missing")]) == 2
    assert "which is not there" in capsys.readouterr().err
    # no display: the native viewer cannot open, the message says what to do instead
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert main(["view", str(run_dir)]) == 2
    err = capsys.readouterr().err
    assert "no display" in err and "masmpc view OUT_DIR --web" in err
    # no viewer anywhere
    monkeypatch.setattr("scenarios.view.sys.executable", str(tmp_path / "python"))
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["view", str(run_dir), "--web"]) == 2
    assert "no rerun viewer" in capsys.readouterr().err
    assert main(["view", str(run_dir), "--web", "--port", "0"]) == 2


@pytest.mark.parametrize("which", ["port", "grpc_port"])
def test_a_busy_port_is_refused_before_rerun_starts(run_dir, which, monkeypatch):
    def no_spawn(*_a, **_k):
        raise AssertionError("rerun was started")

    monkeypatch.setattr("scenarios.view.subprocess.Popen", no_spawn)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        ports = {"port": free_port(), "grpc_port": free_port(), which: busy.getsockname()[1]}
        with pytest.raises(ScenarioError, match=rf"{which}: 127.0.0.1:{ports[which]} is not free \(Address already in "
                                                rf"use\): pick another with --{which.replace('_', '-')}"):
            serve_web(run_dir / "t.rrd", **ports)
