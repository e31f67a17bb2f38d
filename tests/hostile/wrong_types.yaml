name: [1, 2]
lot: "not a mapping"
target: {index: {uniform: [5, 1]}, alignment: sideways}
adversaries: {slot_offset: 1}
