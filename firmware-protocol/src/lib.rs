//! Wire protocol of the vibrotwin sensor gateway (work in progress).
#![no_std]
