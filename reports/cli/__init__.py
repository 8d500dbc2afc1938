"""reports.cli: the ``fdi`` command line.

:mod:`.main` holds the entry point (``reports.cli.main:main``) and the fixed list of
commands; each command is one module: :mod:`.demo`, :mod:`.info`, :mod:`.simulate`,
:mod:`.identify`, :mod:`.validate`, :mod:`.monitor`, :mod:`.assess`. A command parses
arguments, calls public library functions and prints; it computes nothing.
"""

__all__: list[str] = []
