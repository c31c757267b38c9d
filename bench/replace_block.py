#!/usr/bin/env python3
"""Replaces the generated block of a doc, from the line opening with BEGIN to END inclusive, with a file's text.

usage: replace_block.py DOC BLOCK_FILE BEGIN END   (BLOCK_FILE holds the new block, markers included)
A doc without the BEGIN marker gets the block appended. Written atomically (temporary file, then rename)."""
import os
import sys
import tempfile

doc, block, begin, end = sys.argv[1:5]
text = open(doc).read()
if begin in text:
    a, b = text.index(begin), text.index(end) + len(end)
else:
    text = text.rstrip("\n") + "\n\n"
    a = b = len(text)
fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(doc)), prefix=".doc.", suffix=".tmp")
with os.fdopen(fd, "w") as f:
    f.write(text[:a] + open(block).read().rstrip("\n") + text[b:])
os.replace(tmp, doc)
