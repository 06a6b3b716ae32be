"""A deterministic transition table and the index tables that move values along it.

``next_state`` of shape ``(S, A)``: ``next_state[s, a]`` is the state reached by taking
action ``a`` in state ``s``, ``-1`` an action not available in ``s`` (lattice borders).
:func:`validate_transitions` checks a table; :class:`Transitions` derives from it the
gather tables with which the recursions of :mod:`medirl.mdp` pull successor values and
push flow into successors, and :func:`transitions_for` reuses them while the table is
unchanged.
"""

from __future__ import annotations

import weakref

import torch

__all__ = ["Transitions", "transitions_for", "validate_transitions"]


def validate_transitions(next_state: torch.Tensor) -> None:
    """Check that ``next_state`` is a usable ``(S, A)`` transition table.

    Raises ``ValueError`` when the table is not a 2-D integer tensor, when an
    entry lies outside ``[-1, S)``, or when some state has no available action
    (its soft value would be ``-inf`` and its policy undefined).
    """
    if next_state.dim() != 2:
        raise ValueError(f"next_state must have shape (S, A), got {tuple(next_state.shape)}")
    if next_state.dtype not in (torch.int64, torch.int32):
        raise ValueError(f"next_state must be an integer tensor, got {next_state.dtype}")
    n_states = next_state.shape[0]
    if bool(((next_state < -1) | (next_state >= n_states)).any()):
        raise ValueError(f"next_state entries must lie in [-1, {n_states}); -1 marks an unavailable action")
    dead_ends = (next_state < 0).all(dim=1).nonzero().flatten()
    if dead_ends.numel() > 0:
        raise ValueError(f"states without any available action: {dead_ends[:10].tolist()}")


class Transitions:
    """Index tables derived from a validated ``next_state``.

    Every recursion works in *action-major* layout ``(N, A, S)``: the reductions
    over actions then run over contiguous length-S rows, which on CPU is about
    ten times faster than reducing the short trailing ``A`` axis of the public
    ``(..., S, A)`` layout. The log-policy is therefore stored action-major and
    handed out as its transposed ``(..., H, S, A)`` view, so no step pays for a
    transposing copy (a transposed copy or a strided ``exp`` costs several
    times a contiguous one).

    Two movements of per-state quantities along the transitions are needed:

    * *pull* ``x[next_state[s, a]]`` (values of successors), one gather;
    * *push* ``y(s') = sum_{s, a : next_state[s, a] = s'} f(s, a)`` (flow into
      successors). A scatter-add does this for any table, but when every action
      maps distinct states to distinct successors (true for lattice moves,
      which are shifts) each ``(s', a)`` has at most one predecessor and the
      push becomes a gather over the predecessor table plus a sum over ``A``,
      which is several times faster than ``index_add`` and has no write
      conflicts.

    Building the tables (validation included) costs about 0.2 ms, a tenth of a
    training-sized soft value iteration, so :func:`_transitions_for` caches them.
    """

    def __init__(self, next_state: torch.Tensor) -> None:
        validate_transitions(next_state)
        n_states, n_actions = next_state.shape
        self.n_states, self.n_actions = n_states, n_actions
        self.derived: dict = {}
        """Tables other modules derive from this one, by their own keys (:meth:`medirl.reachable.ReachablePlan.of`):
        cached with it, so they are built once per table."""
        device = next_state.device
        action_major = next_state.t().long()  # (A, S)
        available = action_major >= 0
        # Index S addresses the padding entry appended to each row by pull().
        self.successor = torch.where(available, action_major, n_states).reshape(-1)
        action_offset = torch.arange(n_actions, device=device).unsqueeze(-1) * n_states
        target_key = (action_offset + action_major)[available]  # flat (a, s') of each move
        source_key = (action_offset + torch.arange(n_states, device=device))[available]  # flat (a, s)
        counts = torch.bincount(target_key, minlength=n_actions * n_states)
        self.predecessor: torch.Tensor | None = None
        if int(counts.max()) <= 1:
            # Index A*S addresses the zero padding entry of a push buffer.
            predecessor = torch.full((n_actions * n_states,), n_actions * n_states, device=device)
            predecessor[target_key] = source_key
            self.predecessor = predecessor

    def pull(self, values: torch.Tensor, fill: float, out: torch.Tensor) -> torch.Tensor:
        """``(N, S) -> (N, A, S)``: ``values[n, next_state[s, a]]``, ``fill`` where unavailable.

        Written into ``out``, a contiguous ``(N, A, S)`` work buffer, which is returned.
        """
        padded = torch.cat([values, values.new_full((values.shape[0], 1), fill)], dim=-1)
        return self.pull_padded(padded, out)

    def value_buffer(self, n_rows: int, fill: float, like: torch.Tensor) -> torch.Tensor:
        """A ``(N, S + 1)`` work buffer for :meth:`pull_padded`: values go into its first S
        columns, the last holds ``fill``."""
        buffer = like.new_empty(n_rows, self.n_states + 1)
        buffer[:, -1] = fill
        return buffer

    def pull_padded(self, padded: torch.Tensor, out: torch.Tensor) -> torch.Tensor:
        """:meth:`pull` of the values in the first S columns of a :meth:`value_buffer` ``padded``
        ``(N, S + 1)``, its last column the fill: a recursion that writes its values there
        pulls them without a copy."""
        torch.index_select(padded, -1, self.successor, out=out.view(padded.shape[0], -1))
        return out

    def push_buffer(self, n_rows: int, like: torch.Tensor) -> torch.Tensor:
        """A ``(N, A*S + 1)`` work buffer for :meth:`push` with a zero last column."""
        buffer = like.new_empty(n_rows, self.n_actions * self.n_states + 1)
        buffer[:, -1] = 0.0
        return buffer

    def flow_view(self, buffer: torch.Tensor) -> torch.Tensor:
        """The ``(N, A, S)`` flow part of a :meth:`push_buffer` (all but the zero column)."""
        return buffer[:, :-1].view(buffer.shape[0], self.n_actions, self.n_states)

    def push(self, buffer: torch.Tensor, scratch: torch.Tensor) -> torch.Tensor:
        """``(N, A*S + 1) -> (N, S)``: sum the flow view of ``buffer`` into successor states.

        ``scratch`` is a contiguous ``(N, A, S)`` work buffer (overwritten).
        """
        if self.predecessor is not None:
            torch.index_select(buffer, -1, self.predecessor, out=scratch.view(buffer.shape[0], -1))
            return scratch.sum(dim=-2)
        totals = buffer.new_zeros(buffer.shape[0], self.n_states + 1)
        # Unavailable moves land in the padding column S, which is dropped.
        totals.index_add_(-1, self.successor, buffer[:, :-1])
        return totals[:, :-1]


_CACHE_SIZE = 8
_transitions_cache: dict[int, tuple[weakref.ref, int, Transitions]] = {}


def transitions_for(next_state: torch.Tensor) -> Transitions:
    """The :class:`Transitions` of ``next_state``, reused while the same tensor is unchanged.

    A table is usually one long-lived tensor (``Lattice.next_state``) passed to
    every call. The cache entry is keyed by the tensor's identity and checked
    against a weak reference (a new tensor at a recycled address misses) and
    against the tensor's version counter, which every in-place write bumps.
    """
    if next_state.is_inference():
        # Inference tensors have no version counter, so a cached entry could go stale.
        return Transitions(next_state)
    entry = _transitions_cache.get(id(next_state))
    if entry is not None and entry[0]() is next_state and entry[1] == next_state._version:
        return entry[2]
    transitions = Transitions(next_state)
    if len(_transitions_cache) >= _CACHE_SIZE:
        _transitions_cache.pop(next(iter(_transitions_cache)))  # oldest first
    _transitions_cache[id(next_state)] = (weakref.ref(next_state), next_state._version, transitions)
    return transitions
