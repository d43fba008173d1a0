"""The `magicmirror` command: one module per subcommand, each with `register(subparsers)`."""
