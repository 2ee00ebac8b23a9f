# Aliases for the scripts; the README's commands work without make too.
.PHONY: demo test check bench
demo:
	./scripts/demo.sh
test:
	./scripts/test.sh
check:
	cargo fmt --all -- --check
	cargo clippy --all-targets -- -D warnings
bench:
	cargo bench
