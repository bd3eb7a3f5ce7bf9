encoder: &e {name: kl, inner: {back: *e}}
