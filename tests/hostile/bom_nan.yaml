name: bom
target: {index: 3}
lot: {slot_width: .nan}
