"""Reads cargo's JSON build messages (`cargo build/test --message-format=json`) on stdin and
prints the path of the executable of the binary target NAME (argv[1]) that cargo built or found
fresh: the path cargo itself uses, whatever the target directory. Fails naming what it saw when
there is not exactly one."""

import json
import sys


def main():
    name = sys.argv[1]
    found = set()
    for line in sys.stdin:
        line = line.strip()
        if not line.startswith("{"):
            continue
        message = json.loads(line)
        if message.get("reason") != "compiler-artifact" or not message.get("executable"):
            continue
        target = message["target"]
        if target["name"] == name and "bin" in target["kind"] and not message["profile"]["test"]:
            found.add(message["executable"])
    if len(found) != 1:
        sys.exit(f"cargo's build output names {len(found)} executables of the binary `{name}`: {sorted(found)}")
    print(found.pop())


if __name__ == "__main__":
    main()
