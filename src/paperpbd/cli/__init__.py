"""The command line: ``python -m paperpbd SUBCOMMAND``; one module per subcommand."""
