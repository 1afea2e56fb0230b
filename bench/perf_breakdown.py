"""Where the samples of `perf script --inline -F ip,sym` fall: FFT butterflies (rustfft,
realfft), the convolution's own loops (the closures of ElasticOperator's three stages:
forward rows, columns with the kernel product, inverse rows), the passes of the iteration
(the closures of solver::iteration::iterate, numbered as in iteration.rs at the time of
writing; a pass fused into a stage is counted as the pass), the load shift (solver::load),
and the rest. `--layout 21cc668` (before issue 6) and `--layout 2f8320e` read profiles of
those commits, whose convolution was one function (`apply`) and whose passes were closures
0-5 and 1-6."""
import collections
import re
import sys

LAYOUTS = {
    "current": {
        "elastic::operator::forward_rows closure 0": "convolution: forward rows (copy in, zero fill)",
        "elastic::operator::convolve_columns closure 0": "convolution: columns (gather, kernel product, scatter)",
        "elastic::operator::inverse_rows closure 0": "convolution: inverse rows",
        "elastic::operator::apply closure 0": "convolution: forward rows (copy in, zero fill)",
        "elastic::operator::apply closure 1": "convolution: inverse rows",
        "solver::iteration::iterate closure 1": "pass A: copy p into the rows of K p (first iteration)",
        "solver::iteration::iterate closure 2": "pass A: gap and its sums (fused, inverse rows of K p)",
        "solver::iteration::iterate closure 3": "pass B: R (only when the fused R cancels)",
        "solver::iteration::iterate closure 4": "pass C: direction, sum g d (fused, forward rows of K d)",
        "solver::iteration::iterate closure 5": "pass E: step, candidates, linear gap update (fused, inverse rows of K d)",
        "solver::iteration::iterate closure 6": "pass C without a step",
        "solver::iteration::iterate closure 7": "pass E without a step",
        "solver::iteration::step_rows closure 0": "pass E: step, candidates, linear gap update (fused, inverse rows of K d)",
        "solver::iteration::iterate closure 8": "pass F: projection, set changes, error (fused, forward rows of the next K p)",
    },
    "2f8320e": {
        "elastic::operator::apply closure 0": "convolution: forward rows (copy in, zero fill)",
        "elastic::operator::apply closure 1": "convolution: columns (gather, kernel product, scatter)",
        "elastic::operator::apply closure 2": "convolution: inverse rows",
        "solver::iteration::iterate closure 1": "pass A: gap and its sums",
        "solver::iteration::iterate closure 2": "pass B: R (only when the fused R cancels)",
        "solver::iteration::iterate closure 3": "pass C: direction, sum g d",
        "solver::iteration::iterate closure 4": "pass D: sum t d",
        "solver::iteration::iterate closure 5": "pass E: step, candidates, linear gap update",
        "solver::iteration::iterate closure 6": "pass F: projection, set changes, error",
    },
    "21cc668": {
        "elastic::operator::apply closure 0": "convolution: forward rows (copy in, zero fill)",
        "elastic::operator::apply closure 1": "convolution: columns (gather, kernel product, scatter)",
        "elastic::operator::apply closure 2": "convolution: inverse rows",
        "solver::iteration::iterate closure 0": "pass A: gap and its sums",
        "solver::iteration::iterate closure 1": "pass B: R",
        "solver::iteration::iterate closure 2": "pass C: direction, sum g d",
        "solver::iteration::iterate closure 3": "pass D: sum t d",
        "solver::iteration::iterate closure 4": "pass E: step, candidates",
        "solver::iteration::iterate closure 5": "pass F: projection, set changes, error",
    },
}
PASSES = LAYOUTS["current"]
CLOSURE = re.compile(r"asperity::(solver::iteration|elastic::operator|solver::load|solver)::"
                     r"[^ ]*?([a-z_]+)::(?:\{closure#(\d+)\}::)?\{closure_env#(\d+)\}")
FUNCTION = re.compile(r"asperity::([a-z_:]+)::([a-z_]+)(<|$| )")


INLINED = re.compile(r"^\{closure#(\d+)\} \(inlined\)")


def classify(frames):
    """Walks from the leaf outwards: the first FFT frame, or the first of asperity's closures,
    decides. A closure the solver hands to a stage of the operator shows, when inlined, only as
    `{closure#N} (inlined)` under the stage's closure: it is counted as iterate's closure N."""
    inlined = None
    for f in frames:
        if "rustfft" in f or "realfft" in f:
            return "FFT butterflies (rustfft, realfft)"
        # The passes' node loops, when the compiler keeps them as functions.
        if ("solver::iteration::Step::apply" in f or "solver::iteration::StepRows::row" in f) \
                and PASSES is LAYOUTS["current"]:
            return PASSES["solver::iteration::iterate closure 5"]
        if "solver::iteration::Direction::apply" in f and PASSES is LAYOUTS["current"]:
            return PASSES["solver::iteration::iterate closure 4"]
        if "solver::iteration::Projection::apply" in f and PASSES is LAYOUTS["current"]:
            return PASSES["solver::iteration::iterate closure 8"]
        m = INLINED.match(f)
        if m and inlined is None:
            inlined = m.group(1)
        m = CLOSURE.search(f)
        if m:
            # A closure within a closure counts as the outer one.
            key = f"{m.group(1)}::{m.group(2)} closure {m.group(3) or m.group(4)}"
            if m.group(1) == "solver::load":
                return "load shift (root search passes)"
            if inlined is not None and m.group(2) in ("forward_rows", "inverse_rows") and PASSES is LAYOUTS["current"]:
                key = f"solver::iteration::iterate closure {inlined}"
            return PASSES.get(key, key)
        m = FUNCTION.search(f)
        if m and "closure" not in f:
            return f"{m.group(1)}::{m.group(2)}"
    return "other (kernel, runtime)"


def main():
    global PASSES
    args = sys.argv[1:]
    if args[:1] == ["--layout"]:
        PASSES = LAYOUTS[args[1]]
        args = args[2:]
    counts = collections.Counter()
    frames = []
    for line in open(args[0], errors="replace"):
        if not line.strip():
            if frames:
                counts[classify(frames)] += 1
            frames = []
        elif line[0] in " \t":
            parts = line.strip().split(None, 1)
            frames.append(parts[-1])
    if frames:
        counts[classify(frames)] += 1
    total = sum(counts.values())
    for key, n in counts.most_common():
        if n / total >= 0.003:
            print(f"{100 * n / total:5.1f} %  {key}")
    print(f"{total} samples")


if __name__ == "__main__":
    main()
