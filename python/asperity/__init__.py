"""asperity: contact of rough surfaces, from measured scans to contact area.

The elastic-perfectly plastic contact of a rough surface against a flat,
solved by the FFT conjugate gradient of the asperity library (the same code
as the `asperity` command line). Quantities are SI floats (m, Pa, N); strings
with a unit ("100GPa", "0.5um") are accepted wherever a length or a pressure
is asked for.

    import asperity
    s = asperity.read("scan.sur")
    c = asperity.Contact(s, modulus="100GPa", pmax="3GPa")
    r = c.solve("10MPa")
    r.area_fraction, r.plastic_fraction, r.pressure  # pressure: numpy [y, x], Pa
"""

from ._asperity import Contact, Error, Profile, Solution, Surface, __version__, batch, read

__all__ = ["Contact", "Error", "Profile", "Solution", "Surface", "__version__", "batch", "read"]
