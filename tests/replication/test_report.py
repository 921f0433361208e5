"""The report renders the judged claims once, for results/README.md and the README block."""

import pytest

from mrta.replication import report
from mrta.replication.claims import Claim


def test_readme_block_is_replaced_between_markers(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{report.README_BEGIN}\nold\n{report.README_END}\nrest\n")
    report.update_readme(readme, "new table")
    assert readme.read_text() == f"intro\n{report.README_BEGIN}\nnew table\n{report.README_END}\nrest\n"
    readme.write_text("no markers")
    with pytest.raises(ValueError, match="no <!-- results:begin -->"):
        report.update_readme(readme, "x")


def test_a_claim_reads_the_same_wherever_it_is_shown():
    paper_claim = Claim("C1", "The policy beats the baselines.", True, "15% at 5x5")
    ours = Claim("O1", "Ours beats srpt.", False, "+9.6% at 5x5", ours=True)
    assert paper_claim.line() == "- **C1, reproduced.** The policy beats the baselines. 15% at 5x5."
    assert ours.line() == "- **O1 (ours), does not hold.** Ours beats srpt. +9.6% at 5x5."
