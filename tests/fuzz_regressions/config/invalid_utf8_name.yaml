name: "café"
data: {window: 32}
