#!/usr/bin/env python3
"""Checks that the folders are the architecture: every #include "folder/x.h" of a source file names its own folder
or one on a lower floor of the README's architecture table, every folder with sources is in that table, and the
tests' helpers (tests/test_support.*, includable from any test) include nothing of the project.
Usage: scripts/check_include_floors.py SOURCE_DIR. Exit 0: clean; 1: each offending include printed."""
import pathlib
import re
import sys

TEST_SUPPORT = "tests/test_support.h"


def floors_from_readme(readme):
    """{folder: floor} from the rows `| floor | `folder/` | ...` of the README's architecture table."""
    floors = {}
    for line in readme.read_text().splitlines():
        m = re.match(r"\|\s*(\d+)\s*\|\s*`([a-z_]+)/`\s*\|", line)
        if m:
            floors[m.group(2)] = int(m.group(1))
    return floors


def main():
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()
    floors = floors_from_readme(root / "README.md")
    if not floors:
        print(f"{root / 'README.md'}: no architecture table with floors found")
        return 1
    problems = []
    sources = [p for p in root.glob("*/**/*") if p.suffix in (".cc", ".h") and p.is_file() and
               not p.relative_to(root).parts[0].startswith((".", "build"))]
    for path in sorted(sources):
        rel = path.relative_to(root)
        folder = rel.parts[0]
        if folder not in floors:
            problems.append(f"{rel}: folder '{folder}/' has no row in README.md's architecture table")
            continue
        is_support = rel.as_posix().startswith("tests/test_support.")
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            m = re.match(r'\s*#\s*include\s+"([a-z_]+)/[^"]+"', line)
            if not m:
                continue
            target = m.group(1)
            included = line.split('"')[1]
            if is_support:
                if target != "tests" or included != TEST_SUPPORT:
                    problems.append(f"{rel}:{number}: the tests' helpers include {included} (they stand on nothing)")
                continue
            if included == TEST_SUPPORT and path.stem.endswith("_test"):
                continue
            if target not in floors:
                continue  # not a project folder (e.g. a system header in quotes)
            if target != folder and floors[target] >= floors[folder]:
                problems.append(f"{rel}:{number}: {folder}/ (floor {floors[folder]}) includes {included} "
                                f"({target}/, floor {floors[target]}): only lower floors")
    for p in problems:
        print(p)
    print(f"{len(sources)} sources, {len(floors)} folders: "
          + ("clean" if not problems else f"{len(problems)} includes against the floors"))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
