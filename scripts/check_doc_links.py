#!/usr/bin/env python3
"""Checks that every link to a section of a Markdown page names a section that exists.

Usage: check_doc_links.py ROOT

Looks at the repository's sources and pages under ROOT (*.h, *.cc, *.md, *.py, *.sh; not build*,
out or hidden folders) for
  - Markdown links with an anchor, [text](<page>.md#<anchor>) or [text](#<anchor>), the page
    relative to the page that holds the link;
  - pointers in comments and text, docs/<page>.md#<anchor>, relative to ROOT (the headers'
    "Method: docs/METHODS.md#..." lines).
An anchor is a heading's GitHub slug: lower case, characters other than letters, digits, spaces,
'-' and '_' dropped, spaces turned into '-', and "-1", "-2", ... added to repeated headings.
Headings inside ``` fences and links inside `code spans` of a page do not count. Exits 0 when
every link resolves, 1 naming each one that does not (file:line, the link, and the page's anchors
that come closest), 2 on unreadable input.
"""

import difflib
import os
import re
import sys

SOURCES = (".h", ".cc", ".md", ".py", ".sh")
MD_LINK = re.compile(r"\]\(([^)#\s]*)#([^)\s]+)\)")
POINTER = re.compile(r"(?<![\w/.])(docs/[A-Za-z0-9_]+\.md)#([A-Za-z0-9_-]+)")


def slug(heading):
    text = heading.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors_of(path, cache={}):
    if path not in cache:
        anchors, seen, fenced = set(), {}, False
        with open(path, encoding="utf-8") as f:
            for line in f:
                if line.lstrip().startswith("```"):
                    fenced = not fenced
                    continue
                m = re.match(r"^(#{1,6})\s+(.*?)\s*#*\s*$", line)
                if fenced or not m:
                    continue
                s = slug(m.group(2))
                n = seen.get(s, 0)
                seen[s] = n + 1
                anchors.add(s if n == 0 else "%s-%d" % (s, n))
        cache[path] = anchors
    return cache[path]


def files(root):
    for folder, dirs, names in os.walk(root):
        dirs[:] = [d for d in dirs if not d.startswith((".", "build", "out"))]
        for name in names:
            if name.endswith(SOURCES):
                yield os.path.join(folder, name)


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    root = os.path.abspath(argv[1])
    problems, checked = [], 0
    for path in sorted(files(root)):
        try:
            with open(path, encoding="utf-8") as f:
                lines = f.read().split("\n")
        except (OSError, UnicodeDecodeError) as e:
            print("%s: %s" % (path, e), file=sys.stderr)
            return 2
        for number, line in enumerate(lines, 1):
            links = []
            if path.endswith(".md"):
                line = re.sub(r"`[^`]*`", "", line)  # code spans show links, they are not links
                for m in MD_LINK.finditer(line):
                    page = m.group(1)
                    if page and not page.endswith(".md"):
                        continue
                    target = os.path.normpath(os.path.join(os.path.dirname(path), page)) if page else path
                    links.append((m.group(0), target, m.group(2)))
            for m in POINTER.finditer(line):
                link = (m.group(0), os.path.join(root, m.group(1)), m.group(2))
                if not any(t == link[1] and a == link[2] for _, t, a in links):
                    links.append(link)
            for text, target, anchor in links:
                checked += 1
                where = "%s:%d" % (os.path.relpath(path, root), number)
                if not os.path.isfile(target):
                    problems.append("%s: %s: no page %s" % (where, text, os.path.relpath(target, root)))
                    continue
                anchors = anchors_of(target)
                if anchor not in anchors:
                    near = difflib.get_close_matches(anchor, sorted(anchors), n=2)
                    problems.append("%s: %s: %s has no section '%s'%s" %
                                    (where, text, os.path.relpath(target, root), anchor,
                                     " (closest: %s)" % ", ".join(near) if near else ""))
    for p in problems:
        print(p)
    print("%d section links checked, %d broken" % (checked, len(problems)))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
