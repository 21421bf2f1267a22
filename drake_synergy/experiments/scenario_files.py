"""What the experiments' scenario files share: the named scenarios of a file."""

from pathlib import Path


def top_level_keys(path: Path) -> list[str]:
    """The named scenarios of a file (its top-level keys)."""
    keys = []
    for line in path.read_text().splitlines():
        if line and not line[0].isspace() and not line.startswith("#") and ":" in line:
            keys.append(line.split(":", 1)[0].strip())
    return keys
