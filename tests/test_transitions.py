"""The transition table's checks (medirl.transitions); its index tables are tested through medirl.mdp."""

from __future__ import annotations

import pytest
import torch

from medirl.transitions import validate_transitions


def test_validate_transitions_errors():
    valid = torch.tensor([[1, 2], [2, -1], [0, 1]])
    validate_transitions(valid)
    validate_transitions(valid.int())
    with pytest.raises(ValueError, match="shape"):
        validate_transitions(torch.zeros(3, dtype=torch.long))
    with pytest.raises(ValueError, match="integer"):
        validate_transitions(torch.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"\[-1, 3\)"):
        validate_transitions(torch.tensor([[0, 1], [2, 3], [0, 0]]))
    with pytest.raises(ValueError, match=r"\[-1, 3\)"):
        validate_transitions(torch.tensor([[0, -2], [2, 1], [0, 0]]))
    with pytest.raises(ValueError, match=r"without any available action: \[1\]"):
        validate_transitions(torch.tensor([[0, 1], [-1, -1], [0, 0]]))
