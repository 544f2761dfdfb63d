# Sourced by learn.sh and runs.sh (not run on its own): the checks their
# arguments share, so that a value is refused before anything starts rather
# than by a node after all four have.
is_uint() { [[ "$1" =~ ^[0-9]+$ ]]; }
# An integer of at most max (both without sign; max of up to 19 digits, as
# the nodes' int64 parameters are). Leading zeros are allowed and read as
# decimal (use $((10#$v))); the value is compared as text, so it never
# overflows bash's arithmetic.
uint_le() {
  is_uint "$1" || return 1
  local v="${1#"${1%%[!0]*}"}"
  v="${v:-0}"
  ((${#v} < ${#2})) || { ((${#v} == ${#2})) && [[ ! "$v" > "$2" ]]; }
}
# A decimal number the nodes read as one (a YAML float). No leading zeros:
# YAML reads "030" as a string; a zero-padded float ("00.5"), which it would
# read as a number, is refused too, for one rule that is easy to state.
NUM_RE='^[+-]?((0|[1-9][0-9]*)(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?$'
is_num() { [[ "$1" =~ $NUM_RE ]]; }
# $1 as a YAML single-quoted string: a node reads back exactly $1 (a path
# with " #" or ": ", a run id such as 123 or true).
yaml_str() { printf "'%s'" "${1//\'/\'\'}"; }
# A number (is_num) within [lo, hi]; awk's complaint about a value it cannot
# hold (1e999) is dropped: the caller says what is wrong.
num_in() { is_num "$1" && awk "BEGIN { exit !($1 >= $2 && $1 <= $3) }" 2> /dev/null; }
