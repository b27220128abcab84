# Build the closed-loop example against the committed generated controller.
#   make            -> ./closed_loop
#   make run        -> prints the trajectory (CSV)
# GEN may point at another folder written by `smcgen compile ... -o DIR`.
CC ?= cc
GEN ?= ../../generated/ch3_cstr
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic

closed_loop: main.c $(GEN)/ch3_cstr.c $(GEN)/ch3_cstr.h $(GEN)/ch3_cstr_casadi.inc
	$(CC) $(CFLAGS) -I$(GEN) -o $@ main.c $(GEN)/ch3_cstr.c -lm

run: closed_loop
	./closed_loop

clean:
	rm -f closed_loop

.PHONY: run clean
