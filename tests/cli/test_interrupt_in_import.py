"""A Ctrl-C that a C extension turns into another error is still an interruption.

A SIGINT landing while a C extension initialises its module comes back as
``ImportError: initialization failed`` (seen once in CI: the real-SIGINT test of
tests/scenario/test_files.py got "internal error: ImportError" and status 1). Here a command
sends itself SIGINT and converts the KeyboardInterrupt as such a module would: status 130 and
the one line "smcgen: interrupted", and the SIGINT handler is restored afterwards.
"""
from __future__ import annotations

import os
import signal

import smcgen.cli as cli


def test_an_interrupt_turned_into_an_import_error(monkeypatch, capsys):
    def analyze(args):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(10**6):      # the handler runs at the next bytecode
                pass
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None
        return 0

    monkeypatch.setattr(cli, "_analyze", analyze)
    before = signal.getsignal(signal.SIGINT)
    assert cli.main(["analyze", "whatever.yaml"]) == 130
    assert capsys.readouterr().err == "smcgen: interrupted\n"
    assert signal.getsignal(signal.SIGINT) is before


def test_a_plain_error_is_not_an_interruption(monkeypatch, capsys):
    def analyze(args):
        raise ImportError("a real import problem")

    monkeypatch.setattr(cli, "_analyze", analyze)
    assert cli.main(["analyze", "whatever.yaml"]) == 1
    assert "internal error: ImportError: a real import problem" in capsys.readouterr().err
