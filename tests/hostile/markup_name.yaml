name: "<img src=x onerror=alert(1)>``|"
description: "<script>alert(1)</script> ``code`` | pipe"
target: {index: 3}
