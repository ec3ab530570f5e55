# Two commands do all set-up and work on a fresh Debian machine (see README.md).
.PHONY: setup main dambreak test validate docs

setup:
	@tools/setup.sh

# The main job: the coarse tsunami-overflow case, permeable and impermeable side by side on the
# two cores, then the two-model comparison (images, levels, discharge, stone displacements).
OVERFLOW = validation/cases/overflow/coarse
main: setup
	.venv/bin/sphdem run $(OVERFLOW)/overflow_coarse_permeable.toml --out out/overflow/permeable --force & \
	.venv/bin/sphdem run $(OVERFLOW)/overflow_coarse_impermeable.toml --out out/overflow/impermeable --force; \
	wait
	.venv/bin/python -m sphdem.validation.cases.overflow.report out/overflow/permeable \
	    --compare out/overflow/impermeable

# The coarse 3D dam break against Martin & Moyce (about a minute).
dambreak: setup
	.venv/bin/sphdem run validation/cases/dambreak/case.toml --out out/dambreak --force

# The test suite (CPU only; CI runs exactly this).
test: setup
	.venv/bin/python -m pytest -n 2 --maxschedchunk 1 -q

validate: setup
	.venv/bin/sphdem validate --quick

docs: setup
	.venv/bin/python -m sphdem.casedoc > docs/case-file.md
