"""Whether the episodes of one records file come out the same, to the bit, in another.

``python docs/_scripts/same_episodes.py OLD.jsonl NEW.jsonl`` pairs each episode of NEW with
the one of OLD of the same agent, env settings, seed and group, and compares the digests of
what the episode did: its outcome, steps, return, path length, every point of its path and its
mean speed (a different control anywhere changes the path). Exit status 1 if any differs.
"""

from __future__ import annotations

import hashlib
import json
import sys

FIELDS = ("outcome", "steps", "return", "path_length_m", "path", "mean_speed_mps")


def key(record: dict) -> tuple:
    return (record["agent"], json.dumps(record["env_kwargs"], sort_keys=True), record["seed"],
            record["group"])  # fmt: skip


def digest(record: dict) -> str:
    return hashlib.sha256(json.dumps([record[f] for f in FIELDS]).encode()).hexdigest()[:16]


def main(old_path: str, new_path: str) -> int:
    with open(old_path) as f:
        old = {key(r): r for r in map(json.loads, filter(str.strip, f))}
    different = 0
    with open(new_path) as f:
        for record in map(json.loads, filter(str.strip, f)):
            before, after = digest(old[key(record)]), digest(record)
            different += before != after
            print(record["agent"], record["env_kwargs"], record["seed"], before, after,
                  "same" if before == after else "DIFFERENT")  # fmt: skip
    print(f"{different} different")
    return int(different > 0)


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:3]))
