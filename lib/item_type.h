/* -*- c++ -*- */
/*
 * Copyright 2026 gr-bistatic authors.
 *
 * SPDX-License-Identifier: GPL-3.0-or-later
 */

#ifndef INCLUDED_BISTATIC_ITEM_TYPE_H
#define INCLUDED_BISTATIC_ITEM_TYPE_H

#include <stdexcept>
#include <string>

namespace gr {
namespace bistatic {

//! A block's stream item type parameter, as GRC names it: "fc32" (complex float) or "sc16"
//! (complex int16). True for sc16; any other value is an invalid_argument naming the block
//! and the parameter.
inline bool is_sc16_item(const std::string& block,
                         const std::string& param,
                         const std::string& value)
{
    if (value != "fc32" && value != "sc16")
        throw std::invalid_argument(block + ": " + param + " must be \"fc32\" or \"sc16\", got \"" +
                                    value + "\"");
    return value == "sc16";
}

} // namespace bistatic
} // namespace gr

#endif /* INCLUDED_BISTATIC_ITEM_TYPE_H */
