"""Schedules of a run's actions (rbcsph.run.schedules): when each is due, and its phase after a resume."""

import time

from rbcsph.run.schedules import EverySteps, EveryTime, Scheduled, Schedules


def due_steps(schedule, times, start=(0, 0.0)):
    schedule.start(*start)
    return [step for step, time in times if schedule.due(step, time)]


def test_every_steps():
    assert due_steps(EverySteps(5), [(s, 0.1 * s) for s in range(1, 21)]) == [5, 10, 15, 20]


def test_every_time_fires_once_per_output_time_and_every_kth():
    times = [(s, 0.3 * s) for s in range(1, 21)]  # outputs at t = 1, 2, ... (interval 1.0)
    assert due_steps(EveryTime(1.0), times) == [4, 7, 10, 14, 17, 20]
    assert due_steps(EveryTime(1.0, every=2), times) == [7, 14, 20]  # outputs 2, 4, 6


def test_every_time_keeps_its_phase_on_resume():
    """Resumed at t = 3.05 (after output 3), the every-2 series continues at outputs 4 and 6
    exactly as the uninterrupted run does."""
    times = [(s, 0.3 * s) for s in range(1, 21)]
    whole = due_steps(EveryTime(1.0, every=2), times)
    resumed = due_steps(EveryTime(1.0, every=2), [(s, t) for s, t in times if t > 3.05], start=(10, 3.0))
    assert resumed == [s for s in whole if s > 10]


def test_round_off_below_an_output_time_counts_as_reaching_it():
    schedule = EveryTime(0.1)
    schedule.start(0, 0.0)
    assert schedule.due(1, 0.1 * (1 - 1e-14)) and not schedule.due(2, 0.15)


def test_schedules_run_in_order():
    calls = []
    schedules = Schedules([Scheduled("a", EverySteps(2), lambda sim: calls.append("a")),
                           Scheduled("b", EverySteps(1), lambda sim: calls.append("b"))])  # fmt: skip
    sim = type("S", (), {"solver": type("Solver", (), {"step_count": 2, "time": 0.0})()})()
    schedules.start(0, 0.0)
    schedules.after_step(sim)
    schedules.run_all(sim)
    assert calls == ["a", "b", "a", "b"]


def test_schedules_sum_each_actions_wall_time():
    schedules = Schedules([Scheduled("slow", EverySteps(1), lambda sim: time.sleep(0.02)),
                           Scheduled("fast", EverySteps(1), lambda sim: None)])  # fmt: skip
    sim = type("S", (), {"solver": type("Solver", (), {"step_count": 1, "time": 0.0})()})()
    schedules.run_all(sim)
    schedules.after_step(sim)
    assert set(schedules.seconds) == {"slow", "fast"}
    assert schedules.seconds["slow"] >= 0.04 > schedules.seconds["fast"] >= 0.0


def test_next_due_is_the_first_step_an_action_is_due():
    """The solver may run next_due's steps, or to the first step that reaches its time, and
    no action falls due in between: the due steps are those of asking after every step."""
    times = [(s, 0.3 * s) for s in range(1, 41)]
    for schedule in (EverySteps(7), EveryTime(1.0), EveryTime(1.0, every=3)):
        expected = due_steps(schedule, times)
        schedules = Schedules([Scheduled("x", schedule, None)])
        schedule.start(0, 0.0)
        found, step = [], 0
        while step < len(times):
            steps, stop = schedules.next_due(step, 0.3 * step)
            step = min(step + steps, next((s for s, t in times if s > step and t >= stop), len(times)))
            if schedule.due(step, 0.3 * step):
                found.append(step)
        assert found == expected, schedule
