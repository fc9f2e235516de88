"""The ``harps`` command line: the entry point (:mod:`harps.cli.main`), argument types and the one
usage error (:mod:`harps.cli.arguments`), shared options, output, stop signals, and one module per
subcommand (``*_command``). The console and the replay viewer are reached through their app
factories only."""
