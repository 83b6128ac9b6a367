# The two commands of a new user: `make demo` and `make test`. Both build their own venv.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
MODEL  := models/chess_nao.yaml
OUT    ?= out

.PHONY: demo test lint schema docs mutation ajv clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev,dask,naoqi]'
	touch $(STAMP)

SHARED ?= ../shared

demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/mmm validate $(MODEL)
	$(BIN)/mmm diagram $(MODEL) -o $(OUT)/chess_nao.svg
	$(BIN)/mmm params $(MODEL) --variant simplified --variant bias_bored
	$(BIN)/mmm chess puzzles mmm_toolkit/contexts/chess/data/puzzles.csv
	$(BIN)/mmm simulate-cohort $(MODEL) --variant simplified --variant bias_bored \
		--participants 10 --seed 1 -o $(OUT)/cohort
	@if [ -d $(SHARED)/data/study_format ]; then \
		$(BIN)/mmm data import-study $(SHARED)/data/study_format --participant demo01 \
			-o $(OUT)/demo01.csv && \
		$(BIN)/mmm data check $(OUT)/demo01.csv --model $(MODEL); \
	else echo "($(SHARED) not found: the sample participant's import is skipped)"; fi
	@echo "demo outputs in $(OUT)/: chess_nao.svg, cohort/, demo01.csv"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

test: lint
	$(BIN)/pytest -q

# Mutation testing of one module (kernels, simulate or checks; mutation/*.toml). cosmic-ray
# edits the module in place and restores it after each mutant: do not edit meanwhile.
MUTATE  ?= checks
SESSION := $(OUT)/mutation-$(MUTATE).sqlite
mutation: $(STAMP)
	mkdir -p $(OUT)
	rm -f $(SESSION)
	$(BIN)/cosmic-ray init mutation/$(MUTATE).toml $(SESSION)
	$(BIN)/cr-filter-operators $(SESSION) mutation/$(MUTATE).toml
	PATH="$(BIN):$$PATH" OMP_NUM_THREADS=1 $(BIN)/cosmic-ray exec mutation/$(MUTATE).toml $(SESSION)
	$(BIN)/cr-report $(SESSION) | tail -3
	git diff --quiet -- mmm_toolkit || echo "WARNING: mmm_toolkit differs from git: restore it"

schema: $(STAMP)
	$(BIN)/mmm schema -o schemas/mmm-model.schema.json

# The generated pages of docs/: the model-file and command-line references and the common
# errors (from running the broken-input corpora of the tests). The tests fail when one is stale.
docs: $(STAMP)
	$(BIN)/mmm schema --markdown -o docs/reference/model-yaml.md
	$(BIN)/python -m mmm_toolkit.cli.reference -o docs/reference/cli.md
	$(BIN)/python tests/errors_page.py -o docs/errors.md

# ajv 8 (strict JSON Schema validator) for tests/spec/test_json_schema_strict.py; needs npm.
ajv:
	npm install --no-audit --no-fund --prefix .tools/node ajv-cli@5 ajv@8

clean:
	rm -rf $(VENV) $(OUT) .tools .pytest_cache .mypy_cache .ruff_cache
