"""Every `bcpo` command the README and docs/ show names a subcommand and options that exist.

Usage: check_commands.py SOURCE_DIR BCPO_EXE

Reads the Markdown pages' code (fenced blocks and inline code spans), takes each command line
that runs `bcpo` (`bcpo ...`, `build/bin/bcpo ...`, `$BCPO ...` is not followed), and asks the
program for `bcpo SUB [BENCH] --help`: the subcommand must exist and every `--option` of the
line must be one the help lists. A page that documents a flag a refactor removed, or a command
renamed, fails here instead of on a reader's machine. Standard library only."""
import pathlib
import re
import subprocess
import sys

PAGES = ["README.md", "docs/*.md", "examples/**/*.md", "CHANGELOG.md"]
# Words after `bcpo` that are not subcommands (prose such as "bcpo is a framework").
COMMAND = re.compile(r"(?:^|[\s`(;&|])(?:build/bin/|\./build/bin/|\S*/bin/)?bcpo\s+([a-z][a-z0-9-]*)(.*)")
# Misspelt on purpose: docs/reliability.md shows the error a typo gets.
DELIBERATE_TYPOS = {"trian"}
OPTION = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*)")


def code_text(page):
    """The page's code: fenced blocks whole, and inline code spans (joined continuation lines)."""
    text = page.read_text()
    out = []
    for block in re.findall(r"```[a-z]*\n(.*?)```", text, flags=re.S):
        out.extend(block.replace("\\\n", " ").splitlines())
    prose = re.sub(r"```.*?```", "", text, flags=re.S)
    out.extend(re.findall(r"`([^`\n]+)`", prose.replace("\n", " ")))
    return out


def help_text(exe, words, cache):
    key = tuple(words)
    if key not in cache:
        done = subprocess.run([exe, *words, "--help"], capture_output=True, text=True)
        cache[key] = done.stdout + done.stderr if done.returncode == 0 else None
    return cache[key]


def main(source, exe):
    root = pathlib.Path(source)
    commands = help_text(exe, [], {}) or ""
    known = set(re.findall(r"^\s{2}([a-z][a-z0-9-]*)\s", commands, flags=re.M))
    cache, problems, checked = {}, [], 0
    pages = sorted({p for pattern in PAGES for p in root.glob(pattern)})
    for page in pages:
        for line in code_text(page):
            for match in COMMAND.finditer(line):
                sub, rest = match.group(1), match.group(2)
                if sub not in known and sub not in DELIBERATE_TYPOS:
                    # Prose in a code span ("bcpo and its plugins") is not a command.
                    if line.lstrip().startswith(("bcpo", "build/bin/bcpo", "./build/bin/bcpo")):
                        problems.append(f"{page.relative_to(root)}: `bcpo {sub}` is no subcommand")
                    continue
                if sub in DELIBERATE_TYPOS:
                    continue
                words = [sub]
                rest = re.split(r"[;&|]|\bthen\b|\bdo\b", rest)[0]
                tokens = rest.split()
                # A nested subcommand (bench sac, grid status, config check) when it has one.
                if tokens and re.fullmatch(r"[a-z][a-z0-9-]*", tokens[0]) and \
                        help_text(exe, [sub, tokens[0]], cache) is not None and \
                        help_text(exe, [sub, tokens[0]], cache) != help_text(exe, [sub], cache):
                    words.append(tokens[0])
                text = help_text(exe, words, cache)
                if text is None:
                    problems.append(f"{page.relative_to(root)}: `bcpo {' '.join(words)}` fails "
                                    "with --help")
                    continue
                listed = set(OPTION.findall(text))
                for option in OPTION.findall(rest):
                    checked += 1
                    if option not in listed:
                        problems.append(f"{page.relative_to(root)}: `bcpo {' '.join(words)}` has "
                                        f"no option {option} (in: {line.strip()[:90]})")
    for p in problems:
        print(p)
    print(f"check_commands: {len(pages)} pages, {checked} options checked, "
          f"{len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
