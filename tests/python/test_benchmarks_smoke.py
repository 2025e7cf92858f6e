"""The benchmark scripts run and print their figures (tiny sizes; no timing asserts)."""
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_stepmap_benchmark_quick():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "stepmap.py"), "--quick"],
                         capture_output=True, text=True, timeout=300, check=True).stdout
    assert "ratio at equal accuracy vs scipy DOP853" in out
    assert "C/CVODE rtol 1e-13, 2 thread(s)" in out and "closed form" in out


def test_regions_benchmark_quick():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "regions.py"), "--quick"],
                         capture_output=True, text=True, timeout=600, check=True).stdout
    assert "closed form (Python)" in out and "speed-up 2 threads / 1 thread" in out


def test_memory_benchmark_quick():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "memory.py"), "--grid", "10", "20"],
                         capture_output=True, text=True, timeout=300, check=True).stdout
    assert "kB per grid state" in out


def test_models_benchmark_quick():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "models.py"), "--quick"],
                         capture_output=True, text=True, timeout=600, check=True).stdout
    assert "leg mass, lead" in out and "the IP's" in out and "LIP stop" in out


def test_closed_form_benchmark_quick():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "closed_form.py"), "--quick"],
                         capture_output=True, text=True, timeout=300, check=True).stdout
    rows = [ln.split() for ln in out.splitlines()[1:-1]]
    assert len(rows) == 2
    for row in rows:  # ... wall s, step maps, max d, sets off, of
        assert int(row[-4]) > 0 and int(row[-1]) > 0
        assert int(row[-2]) == 0 and float(row[-3]) < 1e-8
    assert out.splitlines()[-1] == "sets off in all: 0"
