name: dup
target: {index: 3}
target: {index: 4}
