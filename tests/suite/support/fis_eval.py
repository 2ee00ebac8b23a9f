#!/usr/bin/env python3
"""Independent check of an exported MATLAB .fis: a brute-force Mamdani evaluator.

Reads the .fis written by `elum fis export --format fis`, evaluates it with MATLAB's
semantics (AND = min, implication = min, aggregation = max, centroid) by sampling the
output range at N midpoints, and prints one JSON list of outputs per input line read
from stdin (whitespace-separated numbers, in declared input order). Shares no code with
the Rust engine.
"""
import json
import sys


def parse_fis(text):
    sections, cur = {}, None
    rules = []
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            continue
        if line.startswith("[") and line.endswith("]"):
            cur = line[1:-1]
            sections[cur] = {}
            continue
        if cur == "Rules":
            rules.append(line)
            continue
        key, _, value = line.partition("=")
        sections[cur][key] = value

    def variable(sec):
        lo, hi = (float(v) for v in sec["Range"].strip("[]").split())
        mfs = []
        for k in range(1, int(sec["NumMFs"]) + 1):
            spec = sec["MF%d" % k]
            _, kind, params = spec.split(":", 1)[0], spec.split(":")[1].split(",")[0], spec.split(",", 1)[1]
            kind = kind.strip("'")
            mfs.append((kind, [float(v) for v in params.strip("[]").split()]))
        return (lo, hi), mfs

    system = sections["System"]
    n_in, n_out = int(system["NumInputs"]), int(system["NumOutputs"])
    assert system["Type"] == "'mamdani'" and system["DefuzzMethod"] == "'centroid'"
    inputs = [variable(sections["Input%d" % i]) for i in range(1, n_in + 1)]
    outputs = [variable(sections["Output%d" % i]) for i in range(1, n_out + 1)]
    parsed = []
    for r in rules:
        lhs, rest = r.split(",", 1)
        cons, rest = rest.split("(", 1)
        weight = float(rest.split(")")[0])
        parsed.append(([int(v) for v in lhs.split()], [int(v) for v in cons.split()], weight))
    return inputs, outputs, parsed


def mf(kind, p, x):
    if kind == "trimf":
        a, b, c = p
        p = [a, b, b, c]
    a, b, c, d = p
    left = (1.0 if x >= a else 0.0) if a == b else (x - a) / (b - a)
    right = (1.0 if x <= d else 0.0) if c == d else (d - x) / (d - c)
    return max(0.0, min(left, 1.0, right))


def evaluate(inputs, outputs, rules, xs, n):
    xs = [min(max(x, lo), hi) for x, ((lo, hi), _) in zip(xs, inputs)]
    alphas = [[0.0] * len(mfs) for _, mfs in outputs]
    for lhs, cons, weight in rules:
        s = 1.0
        for i, t in enumerate(lhs):
            if t == 0:
                continue
            kind, p = inputs[i][1][abs(t) - 1]
            mu = mf(kind, p, xs[i])
            s = min(s, 1.0 - mu if t < 0 else mu)
        s *= weight
        if s > 0.0:
            for o, t in enumerate(cons):
                if t > 0:
                    alphas[o][t - 1] = max(alphas[o][t - 1], s)
    result = []
    for ((lo, hi), mfs), al in zip(outputs, alphas):
        h = (hi - lo) / n
        area = moment = 0.0
        active = [(m, a) for m, a in zip(mfs, al) if a > 0.0]
        for k in range(n):
            z = lo + (k + 0.5) * h
            y = 0.0
            for (kind, p), a in active:
                y = max(y, min(a, mf(kind, p, z)))
            area += y
            moment += y * z
        result.append(moment / area if area > 0.0 else None)
    return result


def main():
    inputs, outputs, rules = parse_fis(open(sys.argv[1]).read())
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 20000
    for line in sys.stdin:
        if line.strip():
            xs = [float(v) for v in line.split()]
            print(json.dumps(evaluate(inputs, outputs, rules, xs, n)))


if __name__ == "__main__":
    main()
