"""The responses an allocation problem is written in: per (source, order), by the surrogates or linearised.

A *source* is one surrogate: ``outer`` and ``inner`` (a race's waviness), ``ball:in_phase``, ``ball:forward``,
``ball:backward`` (a ball order's three bounding phase patterns, docs/model.md section 4.5). Every response is
asked for by its key ``(source, order)``:

- :class:`SurrogateResponse`: the nonlinear surrogates as CasADi expressions (what IPOPT solves on);
- :class:`LinearResponse`: the small-amplitude sensitivities y = g A (what the convex variant, the statistical
  calibration and the bisections read), computed in one pass per source and kept as a table.
"""

from __future__ import annotations

from surrogate.model import OUTPUTS, WavinessSurrogate
from surrogate.physics.waviness import BALL_PATTERNS

LINE_OUTPUTS = tuple(o for o in OUTPUTS if o.startswith("l"))
"""The surrogate's line outputs (``l1_radial``, ``l1_axial``, ...)."""


def sources(part: str) -> list[str]:
    """The surrogates a part needs: its own (``outer``, ``inner``), or one per ball phase pattern (``ball:P``)."""
    return [f"ball:{p}" for p in BALL_PATTERNS] if part == "ball" else [part]


def part_of(source: str) -> str:
    """The part a source belongs to (``ball:forward`` -> ``ball``)."""
    return source.split(":")[0]


def builtin_part_surrogates(parts) -> dict[str, WavinessSurrogate]:
    """The built-in Table 1 surrogate of every source of ``parts`` (see :func:`sources`)."""
    from surrogate.builtin import builtin_surrogate

    out = {}
    for part in parts:
        for src in sources(part):
            race, _, pattern = src.partition(":")
            out[src] = builtin_surrogate(race, pattern or None)
    return out


class LinearResponse:
    """Responses proportional to amplitude: y = g A (the surrogates' small-amplitude sensitivities).

    Parameters
    ----------
    gains : callable(key, rpm, output) -> float
        Sensitivity [um/um] of an output (``radial_rms``, ``l1_axial``, ...) of the response ``key`` =
        (source, order).
    """

    def __init__(self, gains):
        self._gains = gains
        self._cache = {}

    def gain(self, key, rpm, output) -> float:
        cache_key = (key, float(rpm), output)
        if cache_key not in self._cache:
            self._cache[cache_key] = float(self._gains(key, rpm, output))
        return self._cache[cache_key]

    def rows(self, a, columns, rows):
        """The outputs ``rows`` = (key, rpm, output) as one CasADi column: gain x amplitude."""
        import casadi as ca

        gains = [self.gain(key, rpm, name) for key, rpm, name in rows]
        return ca.DM(gains) * ca.vec(a[list(columns)])  # (a column also for a single order)

    @classmethod
    def of_surrogates(cls, surrogates: dict[str, WavinessSurrogate], rpms=None) -> "LinearResponse":
        """Sensitivities of every source; ``rpms`` precomputes every order at those speeds in one pass each."""
        return cls(SourceGains({src: SurrogateGains(s, s.sensitivity_table(s.orders_, rpms) if rpms is not None
                                                    else {}) for src, s in surrogates.items()}))

    def detached(self) -> "LinearResponse":
        """The same gains without the surrogates behind them (tables: what was computed so far), to pickle for
        another process; asking it for a gain outside the tables is an error, not a silent value."""
        twin = LinearResponse(self._gains.detached())
        twin._cache = dict(self._cache)
        return twin


class SurrogateGains:
    """``gains(order, rpm, output)`` of one surrogate, from a table computed in one pass and filled on demand."""

    def __init__(self, surrogate: WavinessSurrogate | None, table: dict):
        self.surrogate = surrogate
        self.table = table

    def __call__(self, order, rpm, output) -> float:
        key = (int(order), float(rpm))
        if key not in self.table:
            if self.surrogate is None:
                raise KeyError(f"order {key[0]} at {key[1]:g} rpm: not in the table of a detached linear response")
            self.table.update(self.surrogate.sensitivity_table([order], [rpm]))
        return self.table[key][output]

    def detached(self) -> "SurrogateGains":
        return SurrogateGains(None, dict(self.table))


class SourceGains:
    """``gains((source, order), rpm, output)``: each key to its source's :class:`SurrogateGains`."""

    def __init__(self, each: dict[str, SurrogateGains]):
        self.each = each

    def __call__(self, key, rpm, output) -> float:
        src, order = key
        return self.each[src](order, rpm, output)

    def detached(self) -> "SourceGains":
        return SourceGains({src: g.detached() for src, g in self.each.items()})


class SurrogateResponse:
    """The nonlinear responses of the sources' surrogates as one CasADi column: each row ``(key, rpm, output)``
    goes to the surrogate its key's source names."""

    def __init__(self, surrogates: dict[str, WavinessSurrogate]):
        self.surrogates = dict(surrogates)

    def rows(self, a, columns, rows):
        import casadi as ca

        groups: dict[str, list[int]] = {}
        for i, (key, _, _) in enumerate(rows):
            groups.setdefault(key[0], []).append(i)
        if len(groups) == 1:  # one source: its rows in order, no permutation
            (src, idx), = groups.items()
            return self.surrogates[src].casadi_rows(a, list(columns), [(k[1], s, o) for k, s, o in rows])
        stacked, order = [], []
        for src, idx in groups.items():
            sub = [(rows[i][0][1], rows[i][1], rows[i][2]) for i in idx]
            stacked.append(self.surrogates[src].casadi_rows(a, [columns[i] for i in idx], sub))
            order.extend(idx)
        n = len(rows)
        perm = ca.DM.triplet(order, list(range(n)), ca.DM.ones(n), n, n)  # row order[p] <- stacked row p
        return ca.mtimes(perm, ca.vertcat(*stacked))
