"""The benchmarks behind ``sphdem bench TARGET``: each module prints a table of figures (never a
timed test). They sit above the library packages they time and import nothing that imports them."""
