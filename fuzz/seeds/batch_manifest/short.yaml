schema_version: 1
run: discover
datasets: [a, b, c]
