# make test  -- create .venv if missing, run every test
# make book  -- create .venv if missing, execute the notebooks, build the HTML
# make bench -- speed of the simulation kernel

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: test book bench clean-venv

# make book PARAMS=my_motor.yaml [BUDGET=reduced] -- the book for your parameters,
# in $(BOOK_OUT); BUDGET=reduced: smaller searches in chapter 07 and the key
# findings, a quick look that the pages state
PARAMS   ?=
BOOK_OUT ?= _build/user
BUDGET   ?= full

$(STAMP): requirements.txt pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps -e .
	$(PY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3" >/dev/null
	@touch $(STAMP)

# The files on pytest-xdist workers, one per core up to 4 (tests/conftest.py);
# the 15 slowest steps are listed at the end.
test: $(STAMP)
	$(PY) -m pytest -n auto --maxprocesses 4 --dist loadfile --durations=15

# Without PARAMS: re-execute the committed notebooks in book/ with the paper's
# values and build _build/html.  With PARAMS: execute into $(BOOK_OUT)/book
# and build $(BOOK_OUT)/_build/html; book/ is left as it is.  The notebooks
# run on every core; study results and unchanged notebooks come from the
# results cache (~/.cache/spmsm/results, keyed on content; SPMSM_CACHE=off
# computes everything).
book: $(STAMP)
ifeq ($(strip $(PARAMS)),)
	$(PY) -m spmsm book --golden
else
	$(PY) -m spmsm book -f $(PARAMS) --out $(BOOK_OUT) --budget $(BUDGET)
endif

bench: $(STAMP)
	$(PY) -m spmsm bench

clean-venv:
	rm -rf $(VENV)
