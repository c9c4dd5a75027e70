"""Checks that two results.json files of a recipe hold the same numbers under the given keys.

usage: same_numbers.py A.json B.json KEY [KEY ...]
Dicts must have the same keys, lists the same lengths, floats agree to 1e-9 (relative; NaN
matches NaN), other values exactly. Exit 1 naming the first differing path.
"""
import json
import math
import sys


def walk(x, y, path):
    if isinstance(x, dict):
        assert isinstance(y, dict) and x.keys() == y.keys(), path
        for k in x:
            walk(x[k], y[k], path + "." + k)
    elif isinstance(x, list):
        assert isinstance(y, list) and len(x) == len(y), path
        for i, (u, v) in enumerate(zip(x, y)):
            walk(u, v, "%s[%d]" % (path, i))
    elif isinstance(x, float) or isinstance(y, float):
        assert (math.isnan(x) and math.isnan(y)) or abs(x - y) <= 1e-9 * max(1, abs(x)), (path, x, y)
    else:
        assert x == y, (path, x, y)


def main():
    a, b = (json.load(open(p)) for p in sys.argv[1:3])
    keys = sys.argv[3:]
    if not keys:
        sys.exit("usage: same_numbers.py A.json B.json KEY [KEY ...]")
    try:
        for k in keys:
            assert k in a and k in b, "missing key " + k
            walk(a[k], b[k], k)
    except AssertionError as e:
        sys.exit("results differ: %s" % (e,))


if __name__ == "__main__":
    main()
