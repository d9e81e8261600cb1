# The whole check on Windows, the lab PC's system: the README's test command (.ci/run) without its
# Debian packages. For a public CI with a Windows runner; Linux's `bash .ci/run` is the check that
# gates. What Windows runs here that Linux cannot: filelock's Windows lock, platformdirs'
# folders, psutil's open files, spawn as the only start method, Windows' own fsync and sharing
# rules. The POSIX-only trials (signals, /dev/shm, chattr, RLIMIT_FSIZE) skip with a reason.
name: windows

on:
  push:
  pull_request:
  workflow_dispatch:

jobs:
  test:
    runs-on: windows-latest
    timeout-minutes: 45
    env:
      QT_QPA_PLATFORM: offscreen
      PYTHONUTF8: "0"  # keep Windows' own code pages: the console tests must hold without it
    steps:
      # The files as committed (LF): tests compare texts byte for byte.
      - run: git config --global core.autocrlf false
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
          cache: pip
      - name: Install the project with its test tools
        run: python -m pip install --disable-pip-version-check -e ".[test]"
      - name: ruff
        run: |
          python -m ruff check .
          python -m ruff format --check .
      - name: mypy
        run: python -m mypy
      - name: import contracts
        run: lint-imports
      - name: tests
        run: python -m pytest -q -p no:cacheprovider -ra
