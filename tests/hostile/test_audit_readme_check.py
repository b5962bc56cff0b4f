"""The README's "An error as you see it" is the output of the command it shows, run on the file
it names (issue 13: every documented command is run by a test).

Found by the audit: the README showed `easc check typo.yaml` with no such file anywhere in the
repository and with messages the checker no longer prints (`expected a finite value > 0` where
it now gives the range, `(0, 1e9] [s]`): no test ran it. The file is now docs/typo.yaml and this
test compares the README's block with the command's output line for line."""

import re

from conftest import ROOT, assert_clean, run


def readme_block():
    text = (ROOT / "README.md").read_text()
    m = re.search(r"```\n\$ (easc check [^\n]+)\n(.*?)\$ echo \$\?\n(\d+)\n```", text, re.S)
    assert m, "the README's `easc check` example block"
    return m.group(1).split()[1:], m.group(2), int(m.group(3))


def test_readme_check_example_is_what_easc_prints(easc_bin):
    args, shown, code = readme_block()
    assert (ROOT / args[-1]).is_file(), f"the README's file {args[-1]} exists"
    p = run(args, cwd=ROOT)
    assert_clean(p, allowed=(1,))
    assert p.returncode == code
    assert (p.stdout + p.stderr).splitlines() == shown.splitlines()
