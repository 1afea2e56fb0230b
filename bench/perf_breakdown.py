"""Where the samples of `perf script --inline -F ip,sym` of an `asperity solve` fall: the FFT
butterflies (rustfft, realfft), the convolution's own loops (ElasticOperator's row and column
stages), the passes of the iteration, the load shift, and the rest.

A pass fused into a row stage of the operator runs in a closure of a `Workspace` method
(src/solver/iteration.rs) that the stage calls on each row; the stage's generic frames name that
closure (`direction_and_step::{closure_env#1}`), so a sample anywhere under it that is not in
the butterflies counts for the pass. Inside a pass the kernels of src/solver/passes.rs decide
where their names survive inlining.

    python3 bench/perf_breakdown.py perf.txt
"""
import collections
import re
import sys

FFT = "FFT butterflies (rustfft, realfft)"
# The kernels of src/solver/passes.rs, when a frame still names them.
KERNELS = [
    ("solver::passes::gap_row", "pass A: the gap and its sums"),
    ("solver::passes::Direction::apply", "pass C: the direction"),
    ("solver::passes::Step::apply", "pass E: the step, the window's sums, the linear gap update"),
    ("solver::passes::Projection::apply", "pass F: the projection"),
]
# The closures of Workspace's methods that the operator's row stages run on each row.
FUSED = {
    ("transform_pressure_rows", "0"): "copy of p into the forward rows of K p (first iteration)",
    ("convolve_gap", "0"): "pass A: the gap and its sums",
    ("direction_and_step", "0"): "passes C and E without a step",
    ("direction_and_step", "1"): "pass C: the direction",
    ("direction_and_step", "2"): "pass E: the step, the window's sums, the linear gap update",
    ("project", "0"): "pass F: the projection",
    ("residual", "0"): "pass B: the residual (only when the sums of pass A cancel)",
    ("complete_pressure", "0"): "the pressure completed from the states (end of a solve)",
}
METHOD = re.compile(r"solver::iteration::\{impl#\d+\}::([a-z_]+)::\{closure_env#(\d+)\}")
STAGE = re.compile(r"elastic::operator::\{impl#\d+\}::(forward_rows|convolve_columns|inverse_rows|apply)")
FUNCTION = re.compile(r"asperity::([a-z_:]+)::([a-z_]+)(<|$| )")


def classify(frames):
    """Leaf first: the butterflies, then a kernel of passes.rs, then the solver closure a stage
    runs (anywhere in the stack), then the operator's own stages, the load shift, any other
    function of asperity."""
    for f in frames:
        if "rustfft" in f or "realfft" in f:
            return FFT
    for f in frames:
        for name, label in KERNELS:
            if name in f:
                return label
        if "solver::load" in f:
            return "load shift (root search passes)"
    for f in frames:
        for closure in METHOD.findall(f):
            if closure in FUSED:
                return FUSED[closure]
    for f in frames:
        m = STAGE.search(f)
        if m:
            stage = m.group(1)
            if stage == "convolve_columns":
                return "convolution: columns (gather, kernel product, scatter)"
            return f"convolution: {stage.replace('_', ' ')} (copies, padding)"
    for f in frames:
        m = FUNCTION.search(f)
        if m and "closure" not in f:
            return f"{m.group(1)}::{m.group(2)}"
    return "other (kernel, runtime)"


def main():
    counts = collections.Counter()
    frames = []
    for line in open(sys.argv[1], errors="replace"):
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
