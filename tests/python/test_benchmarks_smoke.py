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
