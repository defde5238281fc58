# Tests that need a CAN bus: one vcan-run for all of them, because where the
# kernel has no vcan each run boots a micro-VM (about 30 s under TCG).
.PHONY: test-vcan
test-vcan: build
	tools/vcan-run $(PY) -m pytest -q -m vcan tests/py
