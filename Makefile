# The two commands of a new user: `make demo` and `make test`. Both build their own venv.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
MODEL  := models/chess_nao.yaml
OUT    ?= out

.PHONY: demo test lint schema clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev,control]'
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/mmm validate $(MODEL)
	$(BIN)/mmm diagram $(MODEL) -o $(OUT)/chess_nao.svg
	$(BIN)/mmm params $(MODEL)
	$(BIN)/mmm params $(MODEL) --variant simplified --variant bias_bored
	@echo "diagram written to $(OUT)/chess_nao.svg"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

test: lint
	$(BIN)/pytest -q

schema: $(STAMP)
	$(BIN)/mmm schema -o schemas/mmm-model.schema.json

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache
