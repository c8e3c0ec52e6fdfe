"""The curated mutation list (tests/mutation/mutants.toml) stays runnable: every mutant's
`old` text occurs exactly once in its file (a refactor that moves the code must move the
mutant too), and every test it names exists and is marked `independent`."""

import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tests", "mutation"))

import run as mutation  # noqa: E402


def test_every_mutant_applies_and_names_independent_tests():
    mutants = mutation.load_mutants()   # raises naming the mutant whose text has moved
    assert len(mutants) >= 30
    for m in mutants:
        assert m["old"] != m["new"], m["id"]
        for t in m["kills"]:
            if t.startswith("ctest:"):  # a C++ test against an independent answer
                assert os.path.exists(os.path.join(ROOT, "tests", "cpp", t[6:] + ".cpp")), t
                continue
            path, _, name = t.partition("::")
            src = open(os.path.join(ROOT, path), encoding="utf-8").read()
            if not name:
                assert "@pytest.mark.independent" in src, (m["id"], t)
                continue
            name = name.split("[")[0]
            found = re.search(rf"^def {re.escape(name)}\(", src, flags=re.M)
            assert found, (m["id"], t)
            # its decorators: from the blank line above the def
            head = src[src.rfind("\n\n", 0, found.start()):found.start()]
            assert "@pytest.mark.independent" in head, (m["id"], t)
