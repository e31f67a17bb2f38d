name: huge
target: {index: 99999999999999999999999999999999999999999999999999}
lot: {slot_width: 1.0e+308, rows: [{side: north, slots: 1.0e+300}]}
episode: {timeout: 1.0e+9, control_hz: 1000}
