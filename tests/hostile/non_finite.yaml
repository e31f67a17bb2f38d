name: nonfinite
lot: {slot_width: .inf, slot_depth: -.inf, aisle_width: .nan}
target: {index: 3}
victim: {distance: {uniform: [.nan, .inf]}}
episode: {timeout: .inf}
