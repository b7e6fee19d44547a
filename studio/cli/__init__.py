"""The command line: every command's parser and entry point (``python -m studio ...`` and
the ``fatigue-studio`` script, ``studio.cli.entry.run``).

``main``: the parser and the dispatch; ``args``: the argument types and parser every
command shares; ``executor_args``: ``--executor``/``--ray-address``; one ``*_cmd`` module
per command that turns parsed arguments into (JSON payload, text) over a stage's library
functions; ``check_report``: ``check`` and ``report``; ``junit``: check's JUnit XML;
``bench``: ``python -m studio bench``; ``report_screenshot``: the README's picture of a
report. No stage imports this package (tests/test_layers.py).

Kept light on purpose: ``studio.cli.entry`` imports ``studio.cli.args`` before the signal
handlers are installed.
"""
