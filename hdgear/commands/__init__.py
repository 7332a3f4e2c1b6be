"""One module per CLI command. Each defines ``HELP`` (one line), ``add_arguments(parser)``
and ``run(args) -> int``; importing a command module must stay light (argparse only):
heavy imports go inside ``run``."""

#: command name → module, in the order ``hdgear --help`` lists them
COMMANDS = {
    "build": "build",
    "check": "check",
    "conjugate": "conjugate",
    "init": "init",
}
