"""Every special value (zero, subnormals, the double range's ends, NaN, ±inf, malformed
numbers) given alone to every numeric option of every command keeps the bad-input
contract: a deterministic sweep of the values the random fuzz (``test_fuzz_cli``) draws
only sometimes. It found evolve's subnormal --H and --t-end tracebacks. Slow: about a
thousand short runs.
"""

import pytest

from test_fuzz_cli import COMMANDS, _check

#: The fixed values of the fuzz's number strategy, spelled out so the sweep does not
#: depend on hypothesis internals.
SPECIAL_VALUES = ("0", "-0", "1e-320", "5e-324", "1e308", "-1e308", "nan", "inf", "-inf",
                  "1e-300", "1e300", "3.5", "89.99", "90", "", " ", "1e", "0x10", "５",
                  "1_000", "١٢")

CASES = [(name, option) for name, (_, options) in sorted(COMMANDS.items())
         for option in sorted(options) if option not in ("--model", "--theta-col", "--hstop-col", "--methods",
                            "--method", "--theta-range")]


@pytest.mark.slow
@pytest.mark.parametrize("name,option", CASES)
def test_special_values(name, option, assert_bad_input):
    base = COMMANDS[name][0]
    for value in SPECIAL_VALUES:
        _check(name, base, [(option, value)], assert_bad_input)
