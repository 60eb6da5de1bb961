"""Discrete-time SISO filters obtained from continuous designs.

The seeds design filters and controllers in continuous time and implement
them with Tustin's method at the loop's sample rate.  :class:`DiscreteFilter`
does the same: python-control discretises the transfer function
(:func:`control.sample_system`), and the difference equation is run here in
transposed direct form II, one sample at a time, in plain Python (a handful of
multiply-adds is cheaper than any numpy call on arrays this small).  python-control and
scipy.signal are imported by the constructors that discretise (:meth:`DiscreteFilter.from_continuous`,
:meth:`DiscreteCascade.from_zpk`), so that a filter built from given coefficients needs neither.
"""

import numpy as np

from .validation import ConfigError, positive


class DiscreteFilter:
    """A SISO discrete transfer function ``b(z) / a(z)`` stepped sample by sample.

    Parameters
    ----------
    numerator, denominator : sequence of float
        Coefficients in descending powers of ``z``; ``denominator[0]`` must be
        non-zero.  The filter is normalised so that ``a[0] = 1``.
    """

    def __init__(self, numerator, denominator):
        num = [float(c) for c in numerator]
        den = [float(c) for c in denominator]
        if not den or den[0] == 0.0:
            raise ConfigError('filter.denominator', 'leading coefficient must be non-zero')
        if len(num) > len(den):
            raise ConfigError('filter.numerator', 'filter must be proper (deg num <= deg den)')
        num = [0.0] * (len(den) - len(num)) + num
        a0 = den[0]
        self.b = tuple(c / a0 for c in num)
        self.a = tuple(c / a0 for c in den)
        self.order = len(den) - 1
        self.reset()

    @classmethod
    def from_continuous(cls, system, sample_rate_hz, method='tustin'):
        """Discretise a continuous SISO system at ``sample_rate_hz``.

        Parameters
        ----------
        system : control.TransferFunction or control.StateSpace
            Continuous-time SISO design.
        sample_rate_hz : float
            Rate at which :meth:`step` will be called, Hz.
        method : str
            Any method accepted by :func:`control.sample_system`; the seeds
            use ``'tustin'``.
        """
        import control
        rate = positive('sample_rate_hz', sample_rate_hz, 'Hz')
        discrete = control.sample_system(control.tf(system), 1.0 / rate, method=method)
        num, den = control.tfdata(discrete)
        return cls(num[0][0], den[0][0])

    def reset(self, output=0.0, input_value=0.0):
        """Set the internal state to a steady state with the given output and input.

        With ``output = y`` and ``input_value = u`` the next call
        ``step(u)`` returns ``y``.  This is how an integrator is preloaded,
        e.g. a controller started in equilibrium.
        """
        # Transposed DF-II: y = b0 u + s0 ; s_i = b_{i+1} u - a_{i+1} y + s_{i+1}.
        n = self.order
        state = [0.0] * n
        for i in range(n - 1, -1, -1):
            following = state[i + 1] if i + 1 < n else 0.0
            state[i] = self.b[i + 1] * input_value - self.a[i + 1] * output + following
        self._state = state

    @property
    def state(self):
        """The transposed DF-II state ``(s_0, ..., s_{n-1})``."""
        return tuple(self._state)

    def step(self, u):
        """Feed one input sample and return the output sample."""
        b, a, s = self.b, self.a, self._state
        y = b[0] * u + (s[0] if s else 0.0)
        n = self.order
        for i in range(n - 1):
            s[i] = b[i + 1] * u - a[i + 1] * y + s[i + 1]
        if n:
            s[n - 1] = b[n] * u - a[n] * y
        return y


class DiscreteCascade:
    """A high-order discrete filter as a cascade of first- and second-order sections.

    A single polynomial ``b(z) / a(z)`` loses its poles to rounding when they
    crowd near ``z = 1`` (slow poles at a fast rate: the 5th-order (5.48) at 5 kHz
    puts its integrator at ``|z| = 1 + 1e-8``).  Sections keep each pole pair
    exact.

    Parameters
    ----------
    sections : sequence of DiscreteFilter
        Stepped in order, each output feeding the next.
    """

    def __init__(self, sections):
        self.sections = list(sections)
        if not self.sections:
            raise ConfigError('filter.sections', 'needs at least one section')

    @classmethod
    def from_zpk(cls, zeros, poles, gain, sample_rate_hz):
        """Tustin discretisation of ``gain * prod(s - z) / prod(s - p)``, section by section.

        The bilinear map sends each pole and zero exactly (``z = (1 + sT/2) / (1 - sT/2)``,
        extra zeros at ``z = -1``); sections pair the nearest poles and zeros
        (:func:`scipy.signal.zpk2sos`), and a section holding an integrator is
        stepped last so that :meth:`reset` can preload it alone.
        """
        from scipy import signal
        rate = positive('sample_rate_hz', sample_rate_hz, 'Hz')
        zd, pd, kd = signal.bilinear_zpk(np.asarray(zeros, complex), np.asarray(poles, complex), gain, rate)
        sos = signal.zpk2sos(zd, pd, kd, pairing='nearest')
        sections = [DiscreteFilter(row[:3], row[3:]) for row in sos]
        sections.sort(key=lambda f: abs(sum(f.a)) < 1e-12)   # the integrator's a(1) = 0: last
        return cls(sections)

    def reset(self, output=0.0):
        """Zero-input steady state with this output: needs an integrator in the last section."""
        if output and abs(sum(self.sections[-1].a)) >= 1e-12:
            raise ConfigError('filter.reset', 'a non-zero output at zero input needs an integrator')
        for section in self.sections[:-1]:
            section.reset()
        self.sections[-1].reset(output=output)

    def step(self, u):
        """Feed one input sample and return the output sample."""
        for section in self.sections:
            u = section.step(u)
        return u
