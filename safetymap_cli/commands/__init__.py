"""One module per ``safetymap`` subcommand; each defines ``register(subparsers)``."""
