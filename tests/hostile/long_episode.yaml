name: forever
target: {index: 3}
episode: {timeout: 100000, control_hz: 1000}
