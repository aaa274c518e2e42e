"""The math core: numpy and scipy only; imports nothing outside :mod:`odokit.core` but
:mod:`odokit.errors` and :mod:`odokit._validation`."""
