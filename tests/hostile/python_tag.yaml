name: pytag
target: !!python/object/apply:os.system ["echo pwned > /tmp/advtest_pwned"]
