#!/usr/bin/env python3
"""Replaces the generated block of a doc, from the line opening with BEGIN to END inclusive, with a file's text.

usage: replace_block.py DOC BLOCK_FILE BEGIN END   (BLOCK_FILE holds the new block, markers included)
       replace_block.py --mark NAME --writer SCRIPT DOC TEXT_FILE
           (TEXT_FILE is wrapped in "<!-- NAME:begin (written by SCRIPT; do not edit by hand) -->" and
           "<!-- NAME:end -->", and that block replaced)
A doc without the BEGIN marker gets the block appended. Written atomically (temporary file, then rename)."""
import os
import sys
import tempfile

args = sys.argv[1:]
if args[:1] == ["--mark"]:
    if len(args) != 6 or args[2] != "--writer":
        sys.exit(__doc__)
    mark, writer, doc, text_file = args[1], args[3], args[4], args[5]
    begin, end = "<!-- %s:begin" % mark, "<!-- %s:end -->" % mark
    new = "%s (written by %s; do not edit by hand) -->\n%s\n%s" % (begin, writer, open(text_file).read().rstrip("\n"), end)
else:
    if len(args) != 4:
        sys.exit(__doc__)
    doc, block, begin, end = args
    new = open(block).read().rstrip("\n")
text = open(doc).read()
if begin in text:
    a, b = text.index(begin), text.index(end) + len(end)
else:
    text = text.rstrip("\n") + "\n\n"
    a = b = len(text)
fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(doc)), prefix=".doc.", suffix=".tmp")
with os.fdopen(fd, "w") as f:
    f.write(text[:a] + new + text[b:])
os.replace(tmp, doc)
