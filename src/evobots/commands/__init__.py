"""CLI command groups; each module registers its subcommands (see evobots.cli)."""
