name: bin
target: !!binary aGVsbG8=
when: !!timestamp not-a-date
