"""Rows in, core values out: stored readings, adjustments, daily friction and tuning become the
pure ``shimcast.core.estimation`` types, and core times (days since the epoch) become datetimes."""

from collections.abc import Sequence
from datetime import UTC, date, datetime
from typing import NamedTuple

from sqlalchemy import select
from sqlalchemy.orm import Session

from shimcast.compensation.models import CompensationEntry
from shimcast.core import compensation, estimation
from shimcast.core.estimation import wear_clock
from shimcast.core.estimation.wear_clock import Outlook, Plan, UsageDay, WearClock
from shimcast.core.estimation.wear_prior import with_prior
from shimcast.core.mechanics import backlash_removed_deg
from shimcast.core.units import SECONDS_PER_DAY
from shimcast.database import utcnow
from shimcast.estimates.models import AxisEstimate, FilterTuning
from shimcast.estimates.priors import shipped_prior
from shimcast.fleet.models import Axis
from shimcast.fleet.service import drive_of
from shimcast.measurements.models import BacklashMeasurement, CurrentDay, ShimAdjustment
from shimcast.usage.models import AxisUsageDay, HeadCalendar, SiteCalendar


def to_day(moment: datetime) -> float:
    return moment.timestamp() / SECONDS_PER_DAY


def from_day(t_day: float | None) -> datetime | None:
    if t_day is None:
        return None
    return datetime.fromtimestamp(t_day * SECONDS_PER_DAY, UTC)


class AxisUsage(NamedTuple):
    """An axis on a usage clock: the clock, the usage days it was built from and the plan the
    coming days' usage is taken from (None: the recent actual usage); ``what_if``: the plan is
    one asked about, not the one the past was run to (its spread is the day-to-day one)."""

    clock: WearClock
    days: list[UsageDay]
    plan: Plan | None = None
    what_if: bool = False

    def outlook(self, now_day: float) -> Outlook | None:
        return wear_clock.outlook(
            self.days, self.clock.clock, now_day, self.plan, spread_against_plan=not self.what_if
        )

    def to_calendar(self, t_day: float) -> float:
        return self.clock.to_calendar(t_day)


ENCODER_READING_KEYS = ("reversal:", "source:")
"""Idempotency-key prefixes of the ``reversal_probe`` readings Shimcast derives itself from the
motor and load encoders (``POST …/positioning/samples``, the connectors): mechanical readings,
not a probe cycle of the control (docs/compensation.md)."""


def through_control(row: BacklashMeasurement) -> bool:
    """The reading was taken through the control's compensated position."""
    from_encoders = row.key is not None and row.key.startswith(ENCODER_READING_KEYS)
    return row.method in compensation.METHODS_AFTER_COMPENSATION and not from_encoders


Schedule = list[tuple[float, float]]


def compensation_schedule(session: Session, axis: Axis) -> tuple[Schedule, float]:
    """The axis's compensation entries as (day, value_deg), oldest first, and the value before
    the first: 0, or the drive's ``compensated_deg`` when no entry was ever recorded."""
    rows = session.execute(
        select(CompensationEntry.entered_at, CompensationEntry.value_deg)
        .where(CompensationEntry.axis_id == axis.id)
        .order_by(CompensationEntry.entered_at, CompensationEntry.id)
    ).all()
    entries = [(to_day(at), value) for at, value in rows]
    return entries, (0.0 if entries else axis.compensated_deg)


def to_readings(
    session: Session | None,
    axis: Axis,
    rows: Sequence[BacklashMeasurement],
    clock: WearClock | None = None,
) -> list[estimation.Reading]:
    """The rows as the filter's readings, of the mechanical backlash: a reading taken through
    the control's compensation gets the compensation in force at its time added back
    (``compensation.mechanical_backlash_deg``). The schedule is read only when a row needs it;
    without a session (a bulk replay of rows in memory) nothing is added. With ``clock`` (the
    axis's usage clock, ``axis_usage``) their times are on it instead of the calendar."""
    schedule = None
    if session is not None and any(through_control(r) for r in rows):
        schedule = compensation_schedule(session, axis)
    return [to_reading(r, schedule, clock) for r in rows]


def to_reading(
    row: BacklashMeasurement,
    schedule: tuple[Schedule, float] | None = None,
    clock: WearClock | None = None,
) -> estimation.Reading:
    t_day = to_day(row.measured_at)
    backlash_deg = row.backlash_deg
    if schedule is not None and through_control(row):
        in_force = compensation.compensation_at(t_day, *schedule)
        backlash_deg = compensation.mechanical_backlash_deg(backlash_deg, row.method, in_force)
    return estimation.Reading(
        t_day=t_day if clock is None else clock.to_clock(t_day),
        backlash_deg=backlash_deg,
        method=row.method,
        temperature_c=row.temperature_c,
    )


def removed_by_shim_deg(axis: Axis, shim_change_mm: float) -> float:
    """Backlash a shim change closes, by the axis's shim model; a thinner shim (< 0) closes it."""
    drive = drive_of(axis)
    return backlash_removed_deg(
        -shim_change_mm,
        drive.effective_wheel_pitch_radius_mm,
        drive.lead_angle_deg,
        drive.shim_model,
    )


def to_adjustment(
    axis: Axis, row: ShimAdjustment, clock: WearClock | None = None
) -> estimation.Adjustment:
    t_day = to_day(row.performed_at)
    return estimation.Adjustment(
        t_day=t_day if clock is None else clock.to_clock(t_day),
        removed_deg=removed_by_shim_deg(axis, row.shim_change_mm),
        backlash_after_deg=row.backlash_after_deg,
    )


def current_params(session: Session) -> estimation.FilterParams:
    """The newest tuning's parameters (the defaults before the first) with the shipped wear
    prior applied (``priors.shipped_prior``: the band and growth to the limit blend it with the
    fleet's own by weight; a prior file that cannot be used raises ``PriorError``)."""
    tuning = session.scalar(select(FilterTuning).order_by(FilterTuning.id.desc()).limit(1))
    params = (
        estimation.DEFAULT_PARAMS
        if tuning is None
        else estimation.FilterParams.from_dict(tuning.params)
    )
    return with_prior(params, shipped_prior())


def axis_params(
    session: Session, axis: Axis, fleet: estimation.FilterParams | None = None
) -> estimation.FilterParams:
    """The fleet's parameters (``fleet``, read by ``current_params`` if not given) with the
    growth prior of this axis's drive type (same lead and wheel teeth): empirical Bayes over the
    other axes' stored growth estimates (``estimation.fleet_growth_prior``)."""
    growths = session.scalars(
        select(AxisEstimate.growth_deg_per_day)
        .join(Axis, Axis.id == AxisEstimate.axis_id)
        .where(
            Axis.id != axis.id,
            Axis.lead_mm == axis.lead_mm,
            Axis.wheel_teeth == axis.wheel_teeth,
            AxisEstimate.growth_deg_per_day.is_not(None),
            AxisEstimate.n_readings >= 5,
        )
    ).all()
    return estimation.fleet_growth_prior(growths, fleet or current_params(session))


GROWTH_PRIOR_KEY = "growth_prior"
"""Key beside the filter state in ``AxisEstimate.filter_state``: the growth prior (mean, sigma,
deg/day) the state was started from, so a replay for the trend (``replay_params``) runs the very
steps that made the stored state; ``AxisFilterState.from_dict`` ignores the extra key."""


def stored_state(row: AxisEstimate | None) -> estimation.AxisFilterState | None:
    if row is None or row.filter_state is None:
        return None
    return estimation.AxisFilterState.from_dict(row.filter_state)


def state_dict(
    state: estimation.AxisFilterState,
    prior: tuple[float, float],
    usage: AxisUsage | None = None,
) -> dict:
    """What ``AxisEstimate.filter_state`` holds: the state, the growth prior it began from and,
    on a usage clock, that clock's name (``WEAR_CLOCK_KEY``)."""
    out = {**state.to_dict(), GROWTH_PRIOR_KEY: [float(prior[0]), float(prior[1])]}
    if usage is not None:
        out[WEAR_CLOCK_KEY] = usage.clock.clock
    return out


def growth_prior_of(params: estimation.FilterParams) -> tuple[float, float]:
    return (params.growth_prior_deg_per_day, params.growth_prior_sigma_deg_per_day)


def stored_growth_prior(row: AxisEstimate | None) -> tuple[float, float] | None:
    """The growth prior the stored state began from (None for a state stored without one)."""
    if row is None or row.filter_state is None:
        return None
    prior = row.filter_state.get(GROWTH_PRIOR_KEY)
    return None if prior is None else (float(prior[0]), float(prior[1]))


def replay_params(
    session: Session, axis: Axis, row: AxisEstimate | None
) -> estimation.FilterParams:
    """The parameters a replay of the axis needs to arrive at its stored state: the fleet's
    current ones with the growth prior the state began from (the prior only enters a filter's
    first step, and ``axis_params`` would give today's fleet prior, not that one)."""
    fleet = current_params(session)
    prior = stored_growth_prior(row)
    if prior is None:
        return axis_params(session, axis, fleet)
    return fleet.with_updates(
        growth_prior_deg_per_day=prior[0], growth_prior_sigma_deg_per_day=prior[1]
    )


def axis_events(session: Session, axis: Axis, *, void: bool = False):
    """The axis's readings and adjustments, oldest first: the replay's input (those not void),
    or with ``void=True`` the void ones (the trend shows them struck through)."""
    void_reading = BacklashMeasurement.voided_at.is_not(None)
    void_adjustment = ShimAdjustment.voided_at.is_not(None)
    readings_rows = session.scalars(
        select(BacklashMeasurement)
        .where(BacklashMeasurement.axis_id == axis.id, void_reading if void else ~void_reading)
        .order_by(BacklashMeasurement.measured_at, BacklashMeasurement.id)
    ).all()
    adjustment_rows = session.scalars(
        select(ShimAdjustment)
        .where(ShimAdjustment.axis_id == axis.id, void_adjustment if void else ~void_adjustment)
        .order_by(ShimAdjustment.performed_at, ShimAdjustment.id)
    ).all()
    return readings_rows, adjustment_rows


def axes_events(
    session: Session, axes: Sequence[Axis]
) -> dict[int, tuple[list[BacklashMeasurement], list[ShimAdjustment]]]:
    """``axis_events`` (not void) of many axes, one query for the readings and one for the
    adjustments, each axis's oldest first. By axis id (every axis a key)."""
    out: dict[int, tuple[list[BacklashMeasurement], list[ShimAdjustment]]] = {
        axis.id: ([], []) for axis in axes
    }
    if not out:
        return out
    ids = sorted(out)
    readings = session.scalars(
        select(BacklashMeasurement)
        .where(BacklashMeasurement.axis_id.in_(ids), BacklashMeasurement.voided_at.is_(None))
        .order_by(
            BacklashMeasurement.axis_id, BacklashMeasurement.measured_at, BacklashMeasurement.id
        )
    )
    for row in readings:
        out[row.axis_id][0].append(row)
    adjustments = session.scalars(
        select(ShimAdjustment)
        .where(ShimAdjustment.axis_id.in_(ids), ShimAdjustment.voided_at.is_(None))
        .order_by(ShimAdjustment.axis_id, ShimAdjustment.performed_at, ShimAdjustment.id)
    )
    for adjustment in adjustments:
        out[adjustment.axis_id][1].append(adjustment)
    return out


def compensation_schedules(
    session: Session, axes: Sequence[Axis]
) -> dict[int, tuple[Schedule, float]]:
    """``compensation_schedule`` of many axes in one query. By axis id (every axis a key)."""
    entries: dict[int, Schedule] = {axis.id: [] for axis in axes}
    if entries:
        rows = session.execute(
            select(
                CompensationEntry.axis_id, CompensationEntry.entered_at, CompensationEntry.value_deg
            )
            .where(CompensationEntry.axis_id.in_(sorted(entries)))
            .order_by(CompensationEntry.axis_id, CompensationEntry.entered_at, CompensationEntry.id)
        ).all()
        for axis_id, at, value in rows:
            entries[axis_id].append((to_day(at), value))
    return {
        axis.id: (entries[axis.id], 0.0 if entries[axis.id] else axis.compensated_deg)
        for axis in axes
    }


def forecast_for(
    axis: Axis,
    state: estimation.AxisFilterState | None,
    params: estimation.FilterParams,
    as_of: datetime | None = None,
    usage: AxisUsage | None = None,
) -> estimation.Forecast | None:
    """The forecast at ``as_of``; on a usage clock (``usage``) made on it and brought back to
    the calendar through the plan (``forecast_with_usage``)."""
    return forecast_with_usage(axis, state, params, as_of, usage)[0]


def forecast_with_usage(
    axis: Axis,
    state: estimation.AxisFilterState | None,
    params: estimation.FilterParams,
    as_of: datetime | None = None,
    usage: AxisUsage | None = None,
) -> tuple[estimation.Forecast | None, wear_clock.DueUsage | None]:
    """``forecast_for`` and, on a usage clock, the due usage (P10/P50/P90 left)."""
    if state is None:
        return None, None
    as_of_day = to_day(as_of or utcnow())
    if usage is None:
        limit = axis.backlash_limit_deg
        return estimation.forecast(state, params, limit, max(as_of_day, state.t_day)), None
    # The state's time is on the usage clock: the forecast is made at now on that clock.
    now_c = usage.clock.to_clock(as_of_day)
    on_clock = estimation.forecast(state, params, axis.backlash_limit_deg, max(now_c, state.t_day))
    if on_clock is None:
        return None, None
    now_day = max(as_of_day, usage.clock.to_calendar(state.t_day))
    return wear_clock.calendar_forecast(on_clock, usage.clock, usage.outlook(now_day), now_day)


EPOCH_DATE = date(1970, 1, 1)
WEAR_CLOCK_KEY = "wear_clock"
"""Key beside the filter state in ``AxisEstimate.filter_state``: the clock its times are on; a
state without it is on the calendar (as every state stored before usage existed)."""


def to_usage_day(row: AxisUsageDay) -> UsageDay:
    return UsageDay(
        day=(row.date - EPOCH_DATE).days,
        running_h=row.running_h,
        travel_deg=row.travel_deg,
        load_travel_deg=row.load_travel_deg,
    )


def axis_usage(session: Session, axis: Axis, plan: Plan | None | bool = True) -> AxisUsage | None:
    """The axis's usage clock (None: the calendar, as for an axis without usage days): the
    clock ``wear_clock.choose_clock`` picks from its days, and the plan: ``True`` the site's
    stored calendar, a :class:`Plan` that one (a what-if), ``None`` none."""
    rows = session.scalars(
        select(AxisUsageDay).where(AxisUsageDay.axis_id == axis.id).order_by(AxisUsageDay.date)
    ).all()
    clock = usage_clock(axis, rows)
    if clock is None:
        return None
    what_if = isinstance(plan, Plan)
    if plan is True:
        plan = site_plan(session, axis)
    return AxisUsage(clock[0], clock[1], plan if isinstance(plan, Plan) else None, what_if)


def usage_clock(
    axis: Axis, rows: Sequence[AxisUsageDay]
) -> tuple[WearClock, list[UsageDay]] | None:
    """The axis's wear clock from its usage rows (oldest first) and the days it was built
    from; None on the calendar (no rows, too few days of any measure, or forced)."""
    if not rows:
        return None
    days = [to_usage_day(row) for row in rows]
    override = None if axis.wear_clock == "auto" else axis.wear_clock
    clock = wear_clock.build_clock(days, wear_clock.choose_clock(days, override))
    return None if clock is None else (clock, days)


def axes_usage(session: Session, axes: Sequence[Axis]) -> dict[int, AxisUsage | None]:
    """``axis_usage`` (with the stored plans) of many axes: their usage days in one query, the
    head and site calendars of those on a usage clock in one query each. By axis id."""
    rows_by_axis: dict[int, list[AxisUsageDay]] = {axis.id: [] for axis in axes}
    if rows_by_axis:
        query = (
            select(AxisUsageDay)
            .where(AxisUsageDay.axis_id.in_(sorted(rows_by_axis)))
            .order_by(AxisUsageDay.axis_id, AxisUsageDay.date)
        )
        for row in session.scalars(query):
            rows_by_axis[row.axis_id].append(row)
    clocks = {axis.id: usage_clock(axis, rows_by_axis[axis.id]) for axis in axes}
    on_usage = [axis for axis in axes if clocks[axis.id] is not None]
    plans = plans_of(session, on_usage)
    out: dict[int, AxisUsage | None] = {}
    for axis in axes:
        clock = clocks[axis.id]
        out[axis.id] = None if clock is None else AxisUsage(clock[0], clock[1], plans[axis.id])
    return out


def site_plan(session: Session, axis: Axis) -> Plan | None:
    """The stored plan of the axis: its head's own (``PUT /api/v1/heads/{serial}/calendar``),
    else its site's (``PUT /api/v1/sites/{site}/calendar``); None when neither has one (the
    recent actual usage stands in)."""
    calendar = session.get(HeadCalendar, axis.head_id) or session.get(SiteCalendar, axis.head.site)
    return None if calendar is None else to_plan(calendar)


def plans_of(session: Session, axes: Sequence[Axis]) -> dict[int, Plan | None]:
    """``site_plan`` of many axes: the head calendars in one query, the site calendars of the
    heads without one in another. By axis id."""
    if not axes:
        return {}
    head_ids = sorted({axis.head_id for axis in axes})
    heads = {
        c.head_id: c
        for c in session.scalars(select(HeadCalendar).where(HeadCalendar.head_id.in_(head_ids)))
    }
    sites = sorted({axis.head.site for axis in axes if axis.head_id not in heads})
    by_site = (
        {
            c.site: c
            for c in session.scalars(select(SiteCalendar).where(SiteCalendar.site.in_(sites)))
        }
        if sites
        else {}
    )
    out: dict[int, Plan | None] = {}
    for axis in axes:
        calendar = heads.get(axis.head_id) or by_site.get(axis.head.site)
        out[axis.id] = None if calendar is None else to_plan(calendar)
    return out


def to_plan(calendar: SiteCalendar | HeadCalendar) -> Plan:
    hours = [float(h) for h in calendar.hours_by_weekday]
    return Plan(
        (hours[0], hours[1], hours[2], hours[3], hours[4], hours[5], hours[6]),
        tuple(
            (
                (date.fromisoformat(e["from"]) - EPOCH_DATE).days,
                (date.fromisoformat(e["to"]) - EPOCH_DATE).days,
                float(e["hours"]),
            )
            for e in calendar.exceptions
        ),
    )


def stored_usage(session: Session, axis: Axis, row: AxisEstimate | None) -> AxisUsage | None:
    """``axis_usage`` for an axis whose stored state is on a usage clock (or has no state yet);
    None without a query for one on the calendar: every usage write re-runs the axis, which
    stores the clock its state is on."""
    state = None if row is None else row.filter_state
    if state is not None and state.get(WEAR_CLOCK_KEY, "calendar") == "calendar":
        return None
    return axis_usage(session, axis)


def friction_track(session: Session, axis: Axis) -> estimation.FrictionTrack | None:
    """The friction level tracked over the axis's daily current features (None without any)."""
    days = list(
        session.scalars(
            select(CurrentDay).where(CurrentDay.axis_id == axis.id).order_by(CurrentDay.day)
        )
    )
    # Amperes when any day has them; an axis whose connector reports only the drive load in
    # percent is tracked in percent (over_preload compares a relative rise, so either serves).
    in_amperes = any(d.friction_current_a is not None for d in days)
    features = [
        estimation.DailyFriction(
            t_day=float(d.day),
            friction_current_a=d.friction_current_a if in_amperes else d.friction_load_pct,
            duty_a_deg=d.duty_a_deg,
            n_samples=d.n_samples,
            n_steady=d.n_constant_velocity if in_amperes else d.n_steady_load,
        )
        for d in days
    ]
    return estimation.track_friction(features) if features else None
