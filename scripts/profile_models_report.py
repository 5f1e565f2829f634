#!/usr/bin/env python3
"""Where the time of a `perf record -g` run of bench_models goes: reads `perf script` output on
stdin and prints two Markdown tables, CPU-seconds and share per category.

1. By flex op: the burn-flex / burn-backend operation nearest to the sampled instruction on the
   call stack (rayon worker stacks keep the name of the closure's function, e.g.
   `burn_flex::ops::conv::conv3d_impl::{{closure}}`, so worker samples are attributed too).
2. By kernel: what the sampled instruction itself was doing (gemm micro-kernel, im2col packing,
   memset/memcpy, page faults, allocator, rayon idle/steal, ...).

  perf script -i perf.data -F tid,period,ip,sym | profile_models_report.py [--title T]
"""
import re
import sys
from collections import Counter

# (category, substrings of the frame symbol); first rule that matches any frame from the leaf up
INIT = "model init (random weights; not part of a step, left out of the shares)"
OP_RULES = [
    (INIT, ("TensorData::random", "ElementRandom", "Distribution::sampler", "chacha20", "Initializer")),
    ("conv forward (matmap-kernels: im2col + GEMM per image)", ("matmap_kernels::conv_forward",)),
    ("conv backward, input (matmap-kernels: GEMM + col2im)", ("matmap_kernels::conv_input_grad",)),
    ("conv backward, weights (matmap-kernels: im2col + GEMM)", ("matmap_kernels::conv_weight_grad",)),
    ("conv backward (data): conv_transpose", ("conv_transpose",)),
    ("conv backward (weights)", ("conv2d_weight_backward", "weight_grad_no_groups")),
    ("conv forward 1x1 (gemm)", ("conv3d_1x1",)),
    ("conv forward (im2col + gemm)", ("conv3d_impl", "im2col_3d_tile", "conv3d_direct", "conv3d_small_channel",
                                      "ops::conv::gemm_f32", "ops::conv::conv3d_f32")),
    ("max pool", ("max_pool",)),
    ("avg pool", ("avg_pool", "adaptive_avg")),
    ("batch norm (train: stats + backward)", ("batch_norm_train",)),
    ("batch norm (inference)", ("::batch_norm",)),
    ("reductions (sum/mean dim)", ("reduce::", "sum_dim", "mean_dim")),
    ("elementwise binary (add/sub/mul/div)", ("ops::binary", "binary_op", "burn_flex::zip::")),
    ("unary / activation (relu, sqrt, ...)", ("ops::unary", "ops::activation", "relu")),
    ("layout copies (swap_dims / to_contiguous / strided)", ("to_contiguous", "strided_index", "layout", "copy_strided", "copy_2d_tiled")),
    ("matmul (linear)", ("ops::matmul",)),
    ("optimizer (Adam)", ("burn_optim",)),
    ("autodiff graph bookkeeping", ("burn_autodiff",)),
]

KERNEL_RULES = [
    ("gemm micro-kernel", ("microkernel",)),
    ("gemm packing / dispatch", ("gemm_f32", "gemm_common", "gemm::", "nano_gemm", "pulp")),
    ("strided copy (swap_dims → contiguous)", ("copy_2d_tiled", "copy_strided", "to_contiguous")),
    ("im2col / col2im packing", ("im2col", "col2im")),
    ("kernel: page faults, zeroing, scheduling", ("[kernel]",)),
    ("memset / memcpy", ("memset", "memcpy", "memmove")),
    ("allocator (malloc/free/mmap)", ("malloc", "_int_free", "__libc_free", "cfree", "mmap", "munmap", "realloc")),
    ("rayon scheduling / idle", ("rayon", "crossbeam", "sched_yield", "futex", "std::thread")),
]


def classify(stack, rules, leaf_only=False):
    frames = stack[:1] if leaf_only else stack
    for frame in frames:
        for name, keys in rules:
            if any(k in frame for k in keys):
                return name
    return None


def main():
    title = sys.argv[sys.argv.index("--title") + 1] if "--title" in sys.argv else "profile"
    freq = None
    if "--freq" in sys.argv:
        freq = float(sys.argv[sys.argv.index("--freq") + 1])
    ops, kernels = Counter(), Counter()
    total, init = 0, [0]
    stack, period = [], 0
    header = re.compile(r"^\s*(\d+)\s+(\d+)\s*$")

    def flush():
        nonlocal total
        if not stack:
            return
        w = period or 1
        op = classify(stack, OP_RULES)
        kernel = classify(stack, KERNEL_RULES, leaf_only=True)
        if op == INIT:
            init[0] += w
            return
        if op is None and kernel in ("gemm micro-kernel", "gemm packing / dispatch"):
            # gemm's own rayon workers run the tiles; their stacks end in rayon, not in the op
            op = "gemm on a rayon worker (caller not on the stack: conv or matmul)"
        total += w
        ops[op or "other (in flex/burn, unclassified)"] += w
        kernels[kernel or "other compute (flex loops, elementwise)"] += w

    for line in sys.stdin:
        line = line.rstrip("\n")
        m = header.match(line)
        if m:
            flush()
            stack, period = [], int(m.group(2))
            continue
        if not line.strip():
            continue
        parts = line.strip().split(None, 1)
        if len(parts) == 2 and re.fullmatch(r"[0-9a-f]+", parts[0]):
            sym = parts[1]
            if parts[0].startswith("ffffffff"):
                sym = "[kernel] " + sym
            stack.append(sym)
    flush()
    if not total:
        print(f"{title}: no samples", file=sys.stderr)
        sys.exit(1)
    # period is in events (cpu-clock: ns); report CPU-seconds when it is time-based
    unit = 1e-9 if freq is None else 1.0 / freq
    for heading, table in (("flex op", ops), ("kernel (leaf instruction)", kernels)):
        print(f"\n**{title}: by {heading}** ({total * unit:.2f} CPU-s sampled; model init "
              f"{init[0] * unit:.2f} CPU-s left out)\n")
        print(f"| {heading} | CPU-s | share |")
        print("|---|---:|---:|")
        for name, w in table.most_common():
            print(f"| {name} | {w * unit:.2f} | {100.0 * w / total:.1f} % |")


if __name__ == "__main__":
    main()
