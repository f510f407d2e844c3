"""Readers and writers: test records, test matrices, HDF5 datasets, function tables."""

from parashock.io.dataset import Dataset, read_dataset, write_dataset
from parashock.io.hdf5 import read_hdf5, write_hdf5
from parashock.io.matrix_csv import TestMatrix, parse_matrix, read_matrix, write_matrix
from parashock.io.record_csv import parse_record, read_record
from parashock.io.record_write import make_record, write_record
from parashock.records import TestRecord

__all__ = [
    "Dataset",
    "TestMatrix",
    "TestRecord",
    "make_record",
    "parse_matrix",
    "parse_record",
    "read_dataset",
    "read_hdf5",
    "read_matrix",
    "read_record",
    "write_dataset",
    "write_hdf5",
    "write_matrix",
    "write_record",
]
