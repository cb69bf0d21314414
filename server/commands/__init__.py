"""The `motormind` subcommands, one module each. Each module's `register(sub)` adds its
subparser(s) and sets `handler` to the function that runs it; `server/cli.py` only dispatches."""
