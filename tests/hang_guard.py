"""The one time bound in the tests: a guard against a hung subprocess, not a time limit.

No test asserts how long anything takes (performance targets are ratios in
``benchmarks/``). A test that waits on a subprocess or a file still needs a bound, so that
a hang fails the suite rather than blocking CI forever; this one is generous enough for a
machine at many times its usual load (the slowest such wait, the README's commands, takes
about a minute on an idle two-core machine).
"""

HANG_GUARD_S = 1800.0
