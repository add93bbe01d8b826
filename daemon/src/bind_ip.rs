//! `[ros1] bind_ip`: the one address the ROS node's servers (slave API, TCPROS) listen on.
//!
//! The robot's network is shared, so an address that listens on every interface is refused in
//! whatever spelling it comes: `0.0.0.0`, `::`, the IPv4-mapped `::ffff:0.0.0.0` (a dual-stack
//! socket bound to it accepts IPv4 on every interface), the IPv4-compatible `::0.0.0.0` (= `::`), the URL
//! form `[::]`, and the shorthands `inet_aton` takes (`0`, `0.0`, `000.0.0.0`, `0x0.0.0.0`).
//! Multicast and broadcast addresses are refused too: a server cannot listen on them, so they
//! are a mistake. A unicast address of one interface is allowed whether it is loopback or not:
//! on the robot the node must listen on the interface the HSR's master reaches it by.

use std::net::{IpAddr, Ipv6Addr};

/// Why the written address was refused (the `allowed` text of the config error says which
/// spelling it was).
pub type Refusal = &'static str;

/// Parses `text` as the bind address, or says why it is refused.
pub fn parse(text: &str) -> Result<IpAddr, Refusal> {
    if let Some(why) = unspecified_shorthand(text) {
        return Err(why);
    }
    let ip: IpAddr = text
        .trim()
        .parse()
        .map_err(|_| "an IP address of one interface (e.g. 127.0.0.1), without brackets, port or zone")?;
    if let IpAddr::V6(a) = ip {
        if a.is_unspecified() {
            return Err("one interface's address, not :: (also spelt ::0, ::0.0.0.0, 0:0:0:0:0:0:0:0: \
                        every interface; the network is shared)");
        }
        if a.is_multicast() {
            return Err("a unicast address (not multicast: a server cannot listen there)");
        }
    }
    let (v4, mapped) = match ip {
        IpAddr::V4(a) => (Some(a), false),
        IpAddr::V6(a) => (a.to_ipv4_mapped(), true),
    };
    if let Some(a) = v4 {
        if a.is_unspecified() {
            return Err(if mapped {
                "one interface's address, not the IPv4-mapped ::ffff:0.0.0.0 (= 0.0.0.0 on a dual-stack \
                 socket: every IPv4 interface; the network is shared)"
            } else {
                "one interface's address, not 0.0.0.0 (every IPv4 interface; the network is shared)"
            });
        }
        if a.is_multicast() || a.is_broadcast() {
            return Err("a unicast address (not multicast or broadcast: a server cannot listen there)");
        }
    }
    Ok(ip)
}

/// Spellings std does not parse but a resolver or `inet_aton` reads as an unspecified address.
fn unspecified_shorthand(text: &str) -> Option<Refusal> {
    let t = text.trim();
    if let Some(inner) = t.strip_prefix('[').and_then(|r| r.split(']').next()) {
        let bare = inner.split('%').next().unwrap_or("");
        let any = |a: Ipv6Addr| a.is_unspecified() || a.to_ipv4_mapped().is_some_and(|v| v.is_unspecified());
        if bare.parse::<Ipv6Addr>().is_ok_and(any) {
            return Some("one interface's address, not [::] (:: in URL brackets: every interface)");
        }
        return None;
    }
    if t.parse::<IpAddr>().is_err() && inet_aton_is_zero(t) {
        return Some(
            "one interface's address, not a shorthand of 0.0.0.0 (\"0\", \"0.0\", leading zeros, hex: \
             inet_aton reads it as every IPv4 interface)",
        );
    }
    None
}

/// True when `t` is 1 to 4 dot-separated numbers (decimal, 0-prefixed octal or 0x hex, as
/// `inet_aton` takes them) that are all zero.
fn inet_aton_is_zero(t: &str) -> bool {
    let parts: Vec<&str> = t.split('.').collect();
    (1..=4).contains(&parts.len())
        && parts.iter().all(|p| {
            let digits = p.strip_prefix("0x").or_else(|| p.strip_prefix("0X")).unwrap_or(p);
            !p.is_empty() && digits.chars().all(|c| c.is_ascii_hexdigit()) && digits.chars().all(|c| c == '0')
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_spelling_of_every_interface_is_refused_and_says_which() {
        for (text, says) in [
            ("0.0.0.0", "0.0.0.0"),
            ("::", "::"),
            ("::0", "::"),
            ("0:0:0:0:0:0:0:0", "::"),
            ("::ffff:0.0.0.0", "IPv4-mapped"),
            ("::ffff:0:0", "IPv4-mapped"),
            ("0:0:0:0:0:ffff:0:0", "IPv4-mapped"),
            ("::0.0.0.0", "::"),
            ("[::]", "[::]"),
            ("[::ffff:0.0.0.0]", "[::]"),
            ("0", "shorthand"),
            ("0.0", "shorthand"),
            ("0.0.0", "shorthand"),
            ("000.000.000.000", "shorthand"),
            ("0.0.0.00", "shorthand"),
            ("0x0.0.0.0", "shorthand"),
            (" 0.0.0.0 ", "0.0.0.0"),
            ("::ffff:0.0.0.0 ", "IPv4-mapped"),
        ] {
            match parse(text) {
                Err(why) => assert!(why.contains(says), "{text:?}: {why}"),
                Ok(ip) => panic!("{text:?} accepted as {ip}"),
            }
        }
    }

    #[test]
    fn multicast_broadcast_and_non_addresses_are_refused() {
        for text in ["224.0.0.1", "255.255.255.255", "::ffff:255.255.255.255", "ff02::1", "::ffff:239.1.1.1"]
        {
            assert!(parse(text).unwrap_err().contains("unicast"), "{text}");
        }
        for text in ["", "localhost", "127.0.0.1:11311", "fe80::1%eth0", "1.2.3", "[127.0.0.1]"] {
            assert!(parse(text).unwrap_err().contains("IP address"), "{text:?}");
        }
    }

    #[test]
    fn one_interfaces_address_is_allowed() {
        for (text, ip) in [
            ("127.0.0.1", IpAddr::from([127, 0, 0, 1])),
            ("192.168.1.20", IpAddr::from([192, 168, 1, 20])),
            ("::1", IpAddr::from(Ipv6Addr::LOCALHOST)),
            ("::ffff:10.0.0.2", "::ffff:10.0.0.2".parse().unwrap()),
        ] {
            assert_eq!(parse(text), Ok(ip), "{text}");
        }
    }
}
