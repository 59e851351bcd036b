"""SSP files refused with fmu's error naming the file, the element and the value (issue 22): values of SSV
parameters and of our annotation that are not numbers, missing values, corrupt archives (also through
``masmpc run system.ssp``: exit 2, one line); and a fuzz test of mutated SSD files (a master or a
CosimError, nothing else). Our own small C test FMUs (gain -> counter)."""

import shutil
import zipfile

import pytest
from parsers_fuzz_testlib import mutated, read_or_refuse

from fmu import CosimError, FMUComponent, Master, TopologyError
from fmu import ssp as fmu_ssp
from fmu.ssp import read_ssp, write_ssd, write_ssp
from scenarios.cli import main


@pytest.fixture
def system(tmp_path, c_fmus):
    """gain (k = 2) -> counter (increment 4, enabled, scale 2.5, own step 0.005 s), factor 3 and offset 0.5 on
    the connection: an .ssd beside copies of the FMUs (its text holds every SSV type we read)."""
    for name in ("gain", "counter"):
        shutil.copy(c_fmus[name, "2.0"], tmp_path / f"{name}.fmu")
    m = Master(0.01)
    m.add(FMUComponent("g", tmp_path / "gain.fmu", parameters={"k": 2.0}))
    m.add(FMUComponent("c", tmp_path / "counter.fmu", step=0.005,
                       parameters={"increment": 4, "enabled": True, "scale": 2.5}))
    m.connect("g.y", "c.u", factor=3.0, offset=0.5)
    write_ssd(m, tmp_path / "system.ssd", stop_time=0.05)
    return tmp_path / "system.ssd", m


def _edit(path, old: str, new: str):
    text = path.read_text()
    assert old in text, text  # the edit must apply, else the test tests nothing
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(("old", "new", "match"), [
    ('step="0.01"', 'step="fast"', r"system\.ssd: annotation org\.masmpc\.cosim: masmpc:Cosim step='fast' is not "
                                   "a finite number"),
    ('step="0.005"', 'step="nan"', r"component 'c': masmpc:Component step='nan' is not a finite number"),
    ('<ssv:Real value="2.5"', '<ssv:Real value="2,5"', r"system\.ssd: component 'c': parameter 'scale': "
                                                        r"<ssv:Real value='2,5'>: expected a finite number"),
    ('<ssv:Real value="2.5"', '<ssv:Real value="2_5"', r"parameter 'scale': <ssv:Real value='2_5'>"),
    ('<ssv:Real value="2.5"', '<ssv:Real value="\u0661\u0662"', r"parameter 'scale': <ssv:Real value='\u0661\u0662'>"),
    ('<ssv:Real value="2.5" />', "<ssv:Real />", r"parameter 'scale': <ssv:Real> has no value attribute"),
    ('<ssv:Boolean value="true" />', "<ssv:Boolean />", r"parameter 'enabled': <ssv:Boolean> has no value"),
    ('<ssv:Boolean value="true"', '<ssv:Boolean value="yes"', r"<ssv:Boolean value='yes'>: expected true, false"),
    ('<ssv:Integer value="4"', '<ssv:Integer value="4.5"', r"parameter 'increment': <ssv:Integer value='4.5'>: "
                                                            "expected an integer"),
    ('<ssv:Integer value="4"', '<ssv:Integer value="99999999999"', r"expected an integer in \[-2147483648"),
    ('factor="3.0"', 'factor="3_0"', r"connection g\.y -> c\.u: ssc:LinearTransformation factor='3_0' is not a "
                                     "finite number"),
])
def test_bad_values_are_refused_naming_file_element_and_value(system, old, new, match):
    path, _ = system
    with pytest.raises(TopologyError, match=match):
        read_ssp(_edit(path, old, new))


def test_an_ssv_file_with_a_bad_value_is_named(system):
    path, _ = system
    (path.parent / "p.ssv").write_text(
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" '
        'name="p"><ssv:Parameters><ssv:Parameter name="c.scale"><ssv:Real value=""/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet>")
    binding = ('<ssd:ParameterBindings><ssd:ParameterBinding source="p.ssv"/></ssd:ParameterBindings>'
               "</ssd:System>")
    with pytest.raises(TopologyError, match=r"parameter set 'p.ssv': parameter 'c.scale': <ssv:Real value=''>"):
        read_ssp(_edit(path, "</ssd:System>", binding))


def _corrupt_member(ssp, member: str):
    """Flip a byte inside the compressed data of ``member`` (its CRC no longer matches)."""
    with zipfile.ZipFile(ssp) as z:
        info = z.getinfo(member)
    data = bytearray(ssp.read_bytes())
    k = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra) + info.compress_size // 2
    data[k] ^= 0xFF
    ssp.write_bytes(bytes(data))


@pytest.mark.parametrize("member", ["SystemStructure.ssd", "resources/c.fmu"])
def test_a_corrupt_archive_member_is_refused(system, tmp_path, member):
    _, m = system
    ssp = tmp_path / "system.ssp"
    write_ssp(m, ssp, stop_time=0.05)
    _corrupt_member(ssp, member)
    with pytest.raises(TopologyError, match=r"system\.ssp: not a readable SSP archive \(a corrupt zip member"):
        read_ssp(ssp)
    if member == "SystemStructure.ssd":
        with pytest.raises(TopologyError, match="not a readable SSP archive"):
            fmu_ssp.ssd_root(ssp)
    assert not list(tmp_path.glob("masmpc_ssp_*"))  # nothing extracted is left behind


@pytest.mark.parametrize("member", ["SystemStructure.ssd", "resources/c.fmu"])
def test_masmpc_run_of_a_corrupt_archive_exits_2_in_one_line(system, tmp_path, capsys, member):
    _, m = system
    ssp = tmp_path / "system.ssp"
    write_ssp(m, ssp, stop_time=0.05)
    _corrupt_member(ssp, member)
    assert main(["run", str(ssp), "--out", str(tmp_path / "out"), "--no-figures", "--no-rrd"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a readable SSP archive" in err[0], err


def test_masmpc_run_of_a_bad_ssv_value_exits_2_in_one_line(system, tmp_path, capsys):
    path, _ = system
    _edit(path, '<ssv:Real value="2.5"', '<ssv:Real value="lots"')
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-figures", "--no-rrd"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "<ssv:Real value='lots'>: expected a finite number" in err[0], err


def test_an_archive_that_unpacks_beyond_the_bound_is_refused_before_extracting(system, tmp_path, monkeypatch):
    _, m = system
    ssp = tmp_path / "system.ssp"
    write_ssp(m, ssp)
    monkeypatch.setattr(fmu_ssp, "MAX_SSP_UNPACKED_BYTES", 1000, raising=False)  # the FMUs alone are larger
    with pytest.raises(TopologyError, match=r"unpacks to \d+ bytes, expected at most 1000"):
        read_ssp(ssp)


# --------------------------------------------------------------------------- fuzz
def _fuzz(system, seed: int, n: int) -> dict[str, int]:
    path, _ = system
    base = path.read_bytes()
    counts = {"master": 0, "error": 0}
    for i in range(n):
        data = mutated(base, seed, i)
        path.write_bytes(data)
        # TopologyError for the content; CosimError for a value an FMU refuses
        master = read_or_refuse(lambda: read_ssp(path), CosimError, (seed, i), data.decode("utf-8", "replace"))
        if master is None:
            counts["error"] += 1
            continue
        assert isinstance(master, Master) and master.step > 0
        counts["master"] += 1
    return counts


def test_fuzzed_ssd_files_give_a_master_or_a_cosim_error(system):
    counts = _fuzz(system, seed=22, n=150)
    # both outcomes must occur, else the mutator is too weak or too strong (at this seed about 1 in 10 still
    # reads: a mutated indentation, name or value the FMUs accept)
    assert counts["master"] >= 8 and counts["error"] >= 100, counts

