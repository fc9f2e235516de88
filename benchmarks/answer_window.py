"""Does an operator who answers a few seconds after each question get to answer them all?

Run: ``python benchmarks/answer_window.py [--trials 20] [--first-seed 10001] [--delay 3]``.
Plays whole missions with a scripted operator at the console's planner (predictive, batch
budget): whenever a question has been open for ``--delay`` simulated seconds, it answers from the
truth (yes when the relation holds at the target). At 1x a simulated second is a wall-clock
second, so this is the operator at 1x. Reports the share of the questions asked that got that
answer; the rest were cut off by the end of the trial, or ended with no answer (the window closed).
"""

from __future__ import annotations

import time

from harps.cli.arguments import OneLineParser, non_negative_int, positive_float, positive_int
from harps.core.domain.scenario import load_scenario
from harps.core.domain.sensors import NO, YES
from harps.core.mission.events import AnswerGiven, QuestionAsked
from harps.core.mission.session import Session, SessionConfig
from harps.core.planning.decision_maker import LIVE_PLANNER


def play(seed: int, delay_s: float) -> tuple[int, int, int]:
    """(questions asked, answered by the operator, ended by the end of the trial) of one mission."""
    session = Session(load_scenario("default"), SessionConfig(human="operator", planner=LIVE_PLANNER), seed=seed)
    events = []
    while not session.finished:
        pending = session.pending_question
        if pending is not None and session.time - pending[2] >= delay_s:
            events.extend(session.submit_answer(YES if session.question_truth(pending[0]) > 0.5 else NO))
        events.extend(session.step())
    asked = sum(isinstance(e, QuestionAsked) for e in events)
    answers = [e for e in events if isinstance(e, AnswerGiven)]
    answered = sum(a.answer in ("yes", "no") for a in answers)
    cut = sum(a.answer in ("closed_by_capture", "closed_by_timeout") for a in answers)
    return asked, answered, cut


def main() -> None:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=positive_int, default=20, help="trials (default 20)")
    parser.add_argument("--first-seed", type=non_negative_int, default=10001, help="the first trial's seed")
    parser.add_argument(
        "--delay", type=positive_float, default=3.0, help="simulated seconds before the operator answers"
    )
    args = parser.parse_args()
    started = time.perf_counter()
    asked = answered = cut = 0
    for seed in range(args.first_seed, args.first_seed + args.trials):
        a, n, c = play(seed, args.delay)
        asked, answered, cut = asked + a, answered + n, cut + c
    print(
        f"{args.trials} trials (seeds {args.first_seed}-{args.first_seed + args.trials - 1}), operator answering"
        f" {args.delay:g} s after each question: {answered} of {asked} questions answered"
        f" ({answered / max(asked, 1):.3f});"
        f" {cut} cut short by the end of the trial ({time.perf_counter() - started:.0f} s)"
    )


if __name__ == "__main__":
    main()
