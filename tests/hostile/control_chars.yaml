name: "a\nb\x1b[31mred"
"bad\nkey": 1
target: {index: 3}
