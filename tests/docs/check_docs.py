#!/usr/bin/python3
"""Checks that the documentation cannot go stale silently (standard library only).

For README.md, CHANGELOG.md and every docs/**/*.md of the repository:
  - every relative link and image ([text](path), ![alt](path), <img src="path">) names a file or
    folder that exists, and a #anchor names a heading of the page it points to;
  - every `configs/...yaml` path the text names (in prose, backticks or command blocks) exists;
  - every repository path written in backticks (`scripts/test.sh`, `core/include/bcpo/`, ...)
    exists; patterns (`configs/<task>_bcpo.yaml`, `docs/data/NAME`, `runs/...`) are skipped;
and README.md has fewer than 120 lines and no paragraph over 80 words.

Usage: check_docs.py [REPO_ROOT]   (default: two folders above this file). Prints each problem
as FILE:LINE: message and exits 1 when there is one, 0 otherwise."""
import re
import sys
from pathlib import Path

README_MAX_LINES = 120  # README.md must stay under this many lines
PARAGRAPH_MAX_WORDS = 80

LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
IMG_TAG = re.compile(r"<img\s[^>]*src=\"([^\"]+)\"", re.IGNORECASE)
# A configs/ path: not part of a longer path (../configs/x.yaml is a grid file's own relative
# path), and only plain names (configs/<task>_bcpo.yaml and configs/{a,b}.yaml are patterns).
CONFIG_PATH = re.compile(r"(?<![\w./<>{}*-])configs/[A-Za-z0-9_.+/-]*[A-Za-z0-9_+-]\.yaml(?![\w*{}<>])")
FENCE = re.compile(r"^\s*(```|~~~)")
# The repository's top-level folders: a backticked word starting with one is a path to check.
TOP_FOLDERS = ("algorithms/", "bench/", "cmake/", "configs/", "core/", "docs/", "envs/",
               "examples/", "plugins/", "registry/", "scripts/", "tests/", ".ci/")
# Not a literal path: <task>, {a,b}, *, $VAR, [opt], ..., or an upper-case placeholder (NAME, DIR).
PATTERN = re.compile(r"[<>{}*$\[\]]|\.\.\.|(^|/)[A-Z][A-Z0-9_]+(/|$|\.)")


def slug(heading):
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to '-'."""
    text = re.sub(r"`([^`]*)`", r"\1", heading.strip())
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link's text only
    text = text.lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def prose_lines(lines):
    """(line number, text, in_fence) for every line; in_fence is True inside ``` blocks."""
    fenced = False
    for number, line in enumerate(lines, 1):
        if FENCE.match(line):
            yield number, line, True
            fenced = not fenced
            continue
        yield number, line, fenced


def anchors_of(path, cache={}):
    if path not in cache:
        seen = {}
        found = set()
        lines = path.read_text(encoding="utf-8").splitlines()
        for _, line, fenced in prose_lines(lines):
            m = re.match(r"^(#{1,6})\s+(.*?)\s*#*\s*$", line)
            if fenced or not m:
                continue
            base = slug(m.group(2))
            n = seen.get(base, 0)
            seen[base] = n + 1
            found.add(base if n == 0 else f"{base}-{n}")
        for m in re.finditer(r"<a\s+(?:name|id)=\"([^\"]+)\"", "\n".join(lines)):
            found.add(m.group(1))
        cache[path] = found
    return cache[path]


def strip_code_spans(line):
    return re.sub(r"`[^`]*`", "", line)


def check_links(root, page, lines, problems):
    for number, line, fenced in prose_lines(lines):
        if fenced:
            continue
        text = strip_code_spans(line)
        targets = [m.group(1) for m in LINK.finditer(text)]
        targets += [m.group(1) for m in IMG_TAG.finditer(text)]
        for target in targets:
            if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target):  # http:, https:, mailto:
                continue
            path_part, _, anchor = target.partition("#")
            if path_part.startswith("/"):
                problems.append(f"{page}:{number}: absolute link '{target}' (use a relative one)")
                continue
            dest = (page.parent / path_part).resolve() if path_part else page
            if not dest.exists():
                problems.append(f"{page}:{number}: '{target}' does not exist "
                                f"(resolved to {rel(root, dest)})")
                continue
            if root not in dest.parents and dest != root:
                problems.append(f"{page}:{number}: '{target}' points outside the repository")
                continue
            if anchor and dest.suffix == ".md" and anchor not in anchors_of(dest):
                problems.append(f"{page}:{number}: no heading for '#{anchor}' in {rel(root, dest)}")


def check_config_paths(root, page, lines, problems):
    for number, line, _ in prose_lines(lines):
        for m in CONFIG_PATH.finditer(line):
            if not (root / m.group(0)).is_file():
                problems.append(f"{page}:{number}: {m.group(0)} does not exist")


def check_backticked_paths(root, page, lines, problems):
    for number, line, fenced in prose_lines(lines):
        if fenced:
            continue
        for span in re.findall(r"`([^`]+)`", line):
            for word in span.split():
                word = word.strip("(),;:'\"")
                if not word.startswith(TOP_FOLDERS) or PATTERN.search(word):
                    continue
                if CONFIG_PATH.fullmatch(word):
                    continue  # check_config_paths reports it
                if not (root / word).exists():
                    problems.append(f"{page}:{number}: `{word}` does not exist")


def check_readme_shape(page, lines, problems):
    if len(lines) >= README_MAX_LINES:
        problems.append(f"{page}: {len(lines)} lines; the README must stay under "
                        f"{README_MAX_LINES}")
    paragraph, start = [], 0

    def close():
        words = len(" ".join(paragraph).split())
        if words > PARAGRAPH_MAX_WORDS:
            problems.append(f"{page}:{start}: a paragraph of {words} words (at most "
                            f"{PARAGRAPH_MAX_WORDS})")

    for number, line, fenced in prose_lines(lines):
        stripped = line.strip()
        new_block = (fenced or not stripped or stripped.startswith(("|", "#", "![", "<"))
                     or re.match(r"^([-*+]|\d+\.)\s", stripped))
        if new_block and paragraph:
            close()
            paragraph = []
        if fenced or not stripped or stripped.startswith(("|", "#", "![", "<")):
            continue
        if not paragraph:
            start = number
        paragraph.append(stripped)
    if paragraph:
        close()


def rel(root, path):
    try:
        return str(path.relative_to(root))
    except ValueError:
        return str(path)


def main(argv):
    root = Path(argv[1] if len(argv) > 1 else Path(__file__).resolve().parents[2]).resolve()
    pages = [root / "README.md", root / "CHANGELOG.md"]
    pages += sorted((root / "docs").rglob("*.md"))
    pages = [p for p in pages if p.is_file()]
    problems = []
    for page in pages:
        lines = page.read_text(encoding="utf-8").splitlines()
        shown = Path(rel(root, page))
        before = len(problems)
        check_links(root, page, lines, problems)
        check_config_paths(root, page, lines, problems)
        check_backticked_paths(root, page, lines, problems)
        if page.name == "README.md" and page.parent == root:
            check_readme_shape(page, lines, problems)
        for i in range(before, len(problems)):
            problems[i] = problems[i].replace(str(page), str(shown), 1)
    for p in problems:
        print(p)
    print(f"check_docs: {len(pages)} pages, {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
