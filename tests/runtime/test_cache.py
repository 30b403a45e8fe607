"""The compilation cache: one directory per machine, and the loader's false alarms dropped."""

from __future__ import annotations

import subprocess
import sys

from mjxcpg.runtime import cache


def test_the_cache_directory_is_keyed_to_this_machine():
    key = cache.machine_key()
    assert key == cache.machine_key() and len(key) == 16
    assert cache.cache_dir() == cache.CACHE_ROOT / key


def test_an_explicit_cache_directory_wins(monkeypatch, tmp_path):
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path))
    assert cache.configure() == tmp_path


def test_quiet_loader_drops_only_the_loaders_lines():
    code = (
        "import os, sys; from mjxcpg.runtime import cache; cache.quiet_loader(); "
        "os.write(2, b'E1214 cpu_aot_loader.cc:220] Loading XLA:CPU AOT result. SIGILL\\n'); "
        "os.write(2, b'W1214 pjrt_executable.cc:642] Assume version compatibility.\\n'); "
        "os.write(2, b'a real warning\\n'); print('stdout kept'); "
        "raise SystemExit('last words')"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout == "stdout kept\n"
    assert out.stderr == "a real warning\nlast words\n"
