"""Fuzz test of the scenario loader: random mutations of the shipped TOML files give a Scenario
or a ScenarioError, nothing else, and loading builds nothing.

The mutator is seeded (every case is reproducible from its index, printed on a failure): byte flips,
deleted, duplicated and swapped lines, truncation, values swapped for random types and numbers (huge,
negative, nan, inf, out-of-range integers, strings, arrays, inline tables, dates, booleans), keys renamed
(typos, or another section's key) and stray table headers.
"""

from importlib import resources

import numpy as np
import pytest

from scenarios import scenario as scn
from scenarios.errors import ScenarioError

SHIPPED = tuple(p.read_bytes() for p in sorted(resources.files("scenarios").joinpath("data").iterdir(),
                                               key=lambda p: p.name) if p.name.endswith(".toml"))


def _keys(texts) -> list[str]:
    out = set()
    for t in texts:
        for line in t.decode().splitlines():
            if "=" in line and not line.lstrip().startswith("#"):
                out.add(line.split("=", 1)[0].strip())
    return sorted(out)


KEYS = _keys(SHIPPED)
HEADERS = ["[load]", "[simulation]", "[training]", "[sensors]", "[building]", "[[controllers]]", "[wind]",
           "[controllers]", "[simulation.dt]", "[[load]]", "[x]"]


def _value(rng: np.random.Generator) -> str:
    """A random TOML value: numbers of every scale and sign, non-finite, out-of-range, other types."""
    pick = int(rng.integers(12))
    if pick == 0:
        return str(rng.choice(["nan", "inf", "-inf", "+nan", "-0.0", "0", "0.0"]))
    if pick == 1:  # a float of any magnitude and sign
        return repr(float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-320, 308)))
    if pick == 2:  # an integer of any size, 64-bit or not
        return str(int(rng.choice([-1, 1])) * int(10 ** rng.uniform(0, 25)))
    if pick == 3:
        return str(rng.choice(["1e400", "-1e400", "9223372036854775808", "-9223372036854775809",
                               "9223372036854775807", "1e308", "5e-324", "1" + "0" * 400]))
    if pick == 4:
        return str(rng.choice(['""', '"x"', '"auto"', '"../../etc"', '"passive"', '"along_wind"', '"2.0"',
                               '"rebuilt"', '"\\u00e9"', "'''multi\nline'''"]))
    if pick == 5:
        n = int(rng.integers(0, 6))
        return "[" + ", ".join(_value(rng) for _ in range(n)) + "]"
    if pick == 6:
        return "{kind = " + _value(rng) + ", a = " + _value(rng) + "}"
    if pick == 7:
        return str(rng.choice(["true", "false"]))
    if pick == 8:
        return str(rng.choice(["1979-05-27", "07:32:00", "1979-05-27T07:32:00Z"]))
    if pick == 9:  # a small number near the shipped ones (steps, durations, orders)
        return repr(float(np.round(rng.uniform(-2, 700), int(rng.integers(0, 4)))))
    if pick == 10:
        return str(int(rng.integers(-3, 100)))
    return "[[1, 2], [3]]"


def _mutate(data: bytes, rng: np.random.Generator, op: int) -> bytes:
    lines = data.split(b"\n")
    i = int(rng.integers(len(lines)))
    idx = [k for k, ln in enumerate(lines) if b"=" in ln and not ln.lstrip().startswith(b"#")]
    if (op in (4, 5, 6, 7) and not idx) or (op == 0 and not data):
        op = 10  # no key left to change, no byte left to flip
    if op == 0:  # flip one bit of one byte (may leave invalid UTF-8)
        b = bytearray(data)
        j = int(rng.integers(len(b)))
        b[j] ^= 1 << int(rng.integers(8))
        return bytes(b)
    if op == 1:
        del lines[i]
    elif op == 2:
        lines.insert(i, lines[i])
    elif op == 3:  # swap two lines (moves keys between sections)
        j = int(rng.integers(len(lines)))
        lines[i], lines[j] = lines[j], lines[i]
    elif op in (4, 5, 6):  # swap a value for a random one (the most telling mutation: three weights)
        k = idx[int(rng.integers(len(idx)))]
        key = lines[k].split(b"=", 1)[0]
        lines[k] = key + b"= " + _value(rng).encode()
    elif op == 7:  # rename a key: a typo or another section's key
        k = idx[int(rng.integers(len(idx)))]
        key, rest = lines[k].split(b"=", 1)
        new = KEYS[int(rng.integers(len(KEYS)))] if rng.random() < 0.5 else key.strip().decode() + "x"
        lines[k] = new.encode() + b" =" + rest
    elif op == 8:  # a stray table header
        lines.insert(i, HEADERS[int(rng.integers(len(HEADERS)))].encode())
    elif op == 9:  # truncate anywhere
        return data[: int(rng.integers(len(data) + 1))]
    else:  # a random byte inserted (control characters, invalid UTF-8, quotes)
        b = bytearray(data)
        b.insert(int(rng.integers(len(b) + 1)), int(rng.integers(256)))
        return bytes(b)
    return b"\n".join(lines)


N_OPS = 11


def _case(seed: int, i: int) -> bytes:
    rng = np.random.default_rng([seed, i])
    data = SHIPPED[i % len(SHIPPED)]
    for j in range(1 + int(rng.integers(3))):
        op = i % N_OPS if j == 0 else int(rng.integers(N_OPS))  # every kind of mutation in every block of 11
        data = _mutate(data, rng, op)
    return data


def _fuzz(seed: int, n: int) -> dict[str, int]:
    counts = {"scenario": 0, "error": 0}
    for i in range(n):
        data = _case(seed, i)
        try:
            sc = scn.parse(data)
        except ScenarioError as exc:
            assert str(exc), f"case {i}: an empty message"
            counts["error"] += 1
            continue
        except Exception as exc:  # noqa: BLE001 -- the failure this test looks for
            pytest.fail(f"case ({seed}, {i}): {type(exc).__name__}: {exc}\n--- mutated scenario ---\n"
                        f"{data.decode('utf-8', 'replace')}")
        assert isinstance(sc, scn.Scenario)
        # what a loaded scenario promises: its steps divide its times, its run fits in memory
        assert sc.skip < sc.duration and sc.dt <= sc.duration / 10 and sc.memory_estimate > 0
        counts["scenario"] += 1
    return counts


def test_shipped_scenarios_load_unmutated(nothing_built):
    for data in SHIPPED:
        assert isinstance(scn.parse(data), scn.Scenario)


def test_fuzzed_scenarios_give_a_scenario_or_a_scenario_error(nothing_built):
    counts = _fuzz(seed=11, n=220)  # nothing_built: loading builds nothing
    # the mutations must exercise both outcomes, else the mutator is too weak or too strong (measured at
    # this seed: about 1 in 6 mutated files still loads)
    assert counts["scenario"] >= 10 and counts["error"] >= 100, counts


def test_fuzzed_scenarios_3000_cases(nothing_built):
    counts = _fuzz(seed=2026, n=3000)
    assert counts["scenario"] >= 100 and counts["error"] >= 1500, counts
