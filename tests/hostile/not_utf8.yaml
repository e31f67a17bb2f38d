name: x
target: {index: 3}
ÿş garbage
