namespace anglegw {}  // placeholder until the library's first component lands
