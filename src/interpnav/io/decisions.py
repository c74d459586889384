"""One decision record: a line of ``decisions.jsonl`` as the terminal and the figures read it.

The runner writes each decision as JSON (:func:`interpnav.runner.decision_record`, around
:meth:`interpnav.monitor.Decision.to_dict`). :func:`read_decision` is the one reader of such a
line, into a :class:`DecisionRecord`; ``interpnav run``'s terminal view
(:mod:`interpnav.terminal`) and the figures (:mod:`interpnav.viz`) both read the records
through it, and :func:`first_interfering` is the one rule of which decision is "the first
interfering prediction" that both show.

The trees of a record stay the JSON mappings of :func:`interpnav.io.run_dir.tree_to_dict`
unless the reader is given a ``read_tree`` (the figures pass
:meth:`interpnav.viz.TreeView.from_dict`), so the record is generic in its tree type.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar, overload

from interpnav.types import InterpnavError

__all__ = [
    "DecisionRecord",
    "DecisionRecordError",
    "first_interfering",
    "first_learned",
    "read_decision",
    "read_decisions",
]

TreeT = TypeVar("TreeT")
T = TypeVar("T")


class DecisionRecordError(InterpnavError):
    """A decision record lacks a key it must have; the message names where it was read."""


@dataclass(frozen=True, eq=False)
class DecisionRecord(Generic[TreeT]):
    """One decision of a run (one line of ``decisions.jsonl``).

    Parameters
    ----------
    step : int
        Step of the run at which it was made.
    time_s : float
        Its time, s.
    query : {"robot", "ghost"}
        Whose state the monitor was asked with.
    query_state : dict
        ``x``, ``y`` (m), ``heading`` (rad), ``speed`` (m/s), ``lane`` (m) of the queried state.
    mode : str
        The planner's mode after the decision.
    decision : dict
        ``Decision.to_dict()``: predictions with explanations, what-if options, correction,
        command, action, reason, timings.
    local_trees : dict of int to tree
        The local prediction tree of every human that had one (one-class local sets have none).
    correction_tree : tree or None
        The correction tree, when one was fitted.
    learned : dict
        Provenance of the samples learned at run time that the decision rested on
        (``predictions`` and ``chosen_option``, by human id); empty when none.
    nearest_obstacle : dict or None
        ``{"obstacle": i, "distance_m": d}``: the obstacle nearest the robot's centre in a
        map, and how far it is, m; None in open space.
    """

    step: int
    time_s: float
    query: str
    query_state: dict[str, float]
    mode: str
    decision: dict[str, Any]
    local_trees: dict[int, TreeT] = field(default_factory=dict)
    correction_tree: TreeT | None = None
    learned: dict[str, Any] = field(default_factory=dict)
    nearest_obstacle: dict[str, Any] | None = None

    @property
    def obstacle_text(self) -> str:
        """``nearest obstacle 2: 0.84 m`` (from the robot's centre); "" in open space."""
        near = self.nearest_obstacle
        if near is None:
            return ""
        return f"nearest obstacle {int(near['obstacle'])}: {float(near['distance_m']):.2f} m"

    @property
    def passive_safety(self) -> dict[str, Any] | None:
        """The speed limit from what the robot could not see, when it dropped candidates
        (``limit_mps``, ``distance_m``, ``point``, ``occluder``, ``dropped``, ``candidates``;
        :meth:`interpnav.planners.passive_safety.PassiveSafety.explain`), else None."""
        value = self.decision.get("passive_safety")
        return dict(value) if value is not None else None

    @property
    def predictions(self) -> list[dict[str, Any]]:
        """The per-human predictions under the decision's command (``Prediction.to_dict()``)."""
        return list(self.decision.get("predictions") or [])

    @property
    def interfering_ids(self) -> list[int]:
        """Humans predicted interfering under the decision's command."""
        return [int(p["human_id"]) for p in self.predictions if p.get("interfering")]

    @property
    def whatif(self) -> list[dict[str, Any]]:
        """The candidate commands judged, in the order asked (``WhatIfOption.to_dict()`` each):
        rejected ones, then the chosen one or the safety fallback; [] when none were recorded."""
        return list(self.decision.get("whatif") or [])

    @property
    def interfering_predictions(self) -> list[dict[str, Any]]:
        """Every interfering prediction of the decision: under its command first, then under
        each candidate judged, in the order asked."""
        found = [p for p in self.predictions if p.get("interfering")]
        for option in self.whatif:
            found.extend(p for p in option.get("predictions") or [] if p.get("interfering"))
        return found

    @property
    def interfering(self) -> bool:
        """Some person was predicted interfering: under the command, or under a candidate the
        decision judged (a receding-horizon planner such as ``dt-rh`` rejects those, so its
        command is rarely predicted interfering itself). The rule of :func:`first_interfering`.
        """
        return bool(self.interfering_predictions)

    @property
    def flagged_ids(self) -> list[int]:
        """The humans of :attr:`interfering_predictions`, each once, in that order."""
        return list(dict.fromkeys(int(p["human_id"]) for p in self.interfering_predictions))

    @property
    def rests_on_learned(self) -> bool:
        """A leaf the decision used held samples learned at run time."""
        groups = self.learned.values()
        return any(entry["leaf_learned"] for group in groups for entry in group.values())

    @property
    def whatif_fallback(self) -> dict[str, Any] | None:
        """The safety fallback taken when no candidate was clear, None otherwise.

        It is the last option, marked ``fallback`` (records written before the flag: not
        admissible, asked of no local tree), and it is the decision's command.
        """
        options = self.whatif
        if not options:
            return None
        last = options[-1]
        if "fallback" in last:
            if not last["fallback"]:
                return None
        elif last.get("admissible") or last.get("predictions"):
            return None
        command = self.decision.get("command")
        if command is not None and list(last.get("command") or []) != list(command):
            return None
        return last

    @property
    def whatif_rejections(self) -> list[dict[str, Any]]:
        """The options rejected (by a local tree or by the clearance check), in the order asked;
        the safety fallback is not one of them."""
        options = self.whatif
        if self.whatif_fallback is not None:
            options = options[:-1]
        return [o for o in options if not o.get("admissible")]

    def prediction_of(self, human_id: int) -> dict[str, Any] | None:
        """The prediction about ``human_id`` under the command, None when out of range."""
        for p in self.predictions:
            if p.get("human_id") is not None and int(p["human_id"]) == human_id:
                return p
        return None


@overload
def read_decision(
    data: Mapping[str, Any], where: str, read_tree: None = None
) -> DecisionRecord[dict[str, Any]]: ...


@overload
def read_decision(
    data: Mapping[str, Any], where: str, read_tree: Callable[[Mapping[str, Any], str], T]
) -> DecisionRecord[T]: ...


def read_decision(
    data: Mapping[str, Any],
    where: str,
    read_tree: Callable[[Mapping[str, Any], str], Any] | None = None,
) -> DecisionRecord[Any]:
    """Read one ``decisions.jsonl`` line (already parsed).

    Parameters
    ----------
    data : mapping
        The record (:func:`interpnav.runner.decision_record`).
    where : str
        Where it was read (file and line), for error messages.
    read_tree : callable or None
        ``read_tree(tree_json, where)`` makes each tree; None: the trees stay JSON mappings.

    Raises
    ------
    DecisionRecordError
        When ``step``, ``time_s`` or ``decision`` is missing.
    """
    missing = [k for k in ("step", "time_s", "decision") if k not in data]
    if missing:
        raise DecisionRecordError(f"{where}: decision record lacks {', '.join(missing)}")

    def tree(value: Mapping[str, Any], what: str) -> Any:
        return dict(value) if read_tree is None else read_tree(value, f"{where} {what}")

    trees = {
        int(key): tree(value, f"local tree of human {key}")
        for key, value in (data.get("local_trees") or {}).items()
        if value is not None
    }
    correction = data.get("correction_tree")
    return DecisionRecord(
        step=int(data["step"]),
        time_s=float(data["time_s"]),
        query=str(data.get("query", "robot")),
        query_state={k: float(v) for k, v in (data.get("query_state") or {}).items()},
        mode=str(data.get("mode", "")),
        decision=dict(data["decision"]),
        local_trees=trees,
        correction_tree=tree(correction, "correction tree") if correction is not None else None,
        learned=dict(data.get("learned") or {}),
        nearest_obstacle=(
            dict(data["nearest_obstacle"]) if data.get("nearest_obstacle") is not None else None
        ),
    )


def read_decisions(
    records: Iterable[Mapping[str, Any]], where: str = "decisions.jsonl"
) -> list[DecisionRecord[dict[str, Any]]]:
    """Read every record of a run (:attr:`interpnav.io.run_dir.RunRecord.decisions`), trees as
    JSON; record ``n`` (from 1) is named ``where record n`` in errors."""
    return [
        read_decision(data, f"{where} record {number}")
        for number, data in enumerate(records, start=1)
    ]


def first_interfering(records: Iterable[DecisionRecord[T]]) -> DecisionRecord[T] | None:
    """The first record with an interfering prediction (:attr:`DecisionRecord.interfering`),
    or None: the decision ``interpnav run`` prints and the paths figure marks."""
    return next((record for record in records if record.interfering), None)


def first_learned(records: Iterable[DecisionRecord[T]]) -> DecisionRecord[T] | None:
    """The first record in which a leaf held samples learned at run time, or None."""
    return next((record for record in records if record.rests_on_learned), None)
