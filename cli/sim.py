"""``telekit sim ...`` commands (filled in by the simulator module)."""

COMMANDS: list = []
