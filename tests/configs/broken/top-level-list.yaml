# expect: expected a mapping of keys at the top level
- name: broken
