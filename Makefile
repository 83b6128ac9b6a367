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

# The main job: the study in silico on the shipped model (see docs/experiment.md). The fit
# budget is reduced (STARTS starts per stage instead of the model file's 250) to stay within
# minutes on 2 cores; a rerun resumes from the participants finished. The controller is the
# authors' one-step one; a 3-episode look-ahead runs beside it (arm mbc_h3).
PARTICIPANTS ?= 10
STARTS       ?= 40
WORKERS      ?= $(shell nproc 2>/dev/null || echo 2)
demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/mmm validate $(MODEL)
	$(BIN)/mmm diagram $(MODEL) --variant simplified --variant bias_bored -o $(OUT)/chess_nao.svg
	$(BIN)/mmm experiment $(MODEL) --variant simplified --variant bias_bored \
		--participants $(PARTICIPANTS) --seed 1 --starts $(STARTS) --workers $(WORKERS) \
		--extra-horizon 3 -o $(OUT)/experiment
	@echo "The report: $(OUT)/experiment/report.md (figures in $(OUT)/experiment/figures/);"
	@echo "the numbers: $(OUT)/experiment/summary.json; the path diagram: $(OUT)/chess_nao.svg"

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
