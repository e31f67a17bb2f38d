name: ../../etc/passwd
target: {index: 3}
